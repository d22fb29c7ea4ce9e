// A delay line of D >= 1 register stages for a valid bit and W data bits. The pipelined
// units compute combinationally and register the result D times; synthesis with retiming
// would move the stages into the logic, the flop count stays D·(W + 1).
module fx_pipe #(
    parameter integer W = 8,
    parameter integer D = 1
) (
    input  wire         clk,
    input  wire         rst,
    input  wire         in_valid,
    input  wire [W-1:0] in_data,
    output wire         out_valid,
    output wire [W-1:0] out_data
);
    reg [D-1:0] v;
    reg [W-1:0] d [0:D-1];
    integer i;
    always @(posedge clk) begin
        v[0] <= rst ? 1'b0 : in_valid;
        d[0] <= in_data;
        for (i = 1; i < D; i = i + 1) begin
            v[i] <= rst ? 1'b0 : v[i-1];
            d[i] <= d[i-1];
        end
    end
    assign out_valid = v[D-1];
    assign out_data = d[D-1];
endmodule
