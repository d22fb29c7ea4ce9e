// Integer square root, combinational: s = floor(sqrt(m)), exact = (s·s == m). Digit by
// digit, two bits of m per root bit, most significant first. MW must be even.
module fx_isqrt #(
    parameter integer MW = 32
) (
    input  wire [MW-1:0]   m,
    output reg  [MW/2-1:0] s,
    output wire            exact
);
    localparam integer SW = MW / 2;
    reg [SW+1:0] rem;
    reg [SW+1:0] trial;
    integer i;
    always @(*) begin
        rem = {(SW + 2){1'b0}};
        s = {SW{1'b0}};
        for (i = SW - 1; i >= 0; i = i - 1) begin
            rem = {rem[SW-1:0], m[2*i+1], m[2*i]};
            trial = {s, 2'b01};
            if (rem >= trial) begin
                rem = rem - trial;
                s = {s[SW-2:0], 1'b1};
            end else begin
                s = {s[SW-2:0], 1'b0};
            end
        end
    end
    assign exact = (rem == {(SW + 2){1'b0}});
endmodule
