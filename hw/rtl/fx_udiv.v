// Unsigned restoring division, combinational: q = floor(n / d), r = n mod d, for d > 0
// (d = 0 gives q all ones; callers special-case it). One conditional subtract per
// quotient bit, most significant first.
module fx_udiv #(
    parameter integer NW = 32,  // numerator width
    parameter integer DW = 16   // divisor width
) (
    input  wire [NW-1:0] n,
    input  wire [DW-1:0] d,
    output reg  [NW-1:0] q,
    output reg  [DW-1:0] r
);
    reg [DW:0] acc;
    integer i;
    always @(*) begin
        acc = {(DW + 1){1'b0}};
        q = {NW{1'b0}};
        for (i = NW - 1; i >= 0; i = i - 1) begin
            acc = {acc[DW-1:0], n[i]};
            if (acc >= {1'b0, d}) begin
                acc = acc - {1'b0, d};
                q[i] = 1'b1;
            end
        end
        r = acc[DW-1:0];
    end
endmodule
