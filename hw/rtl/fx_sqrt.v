// Correctly rounded square root (docs/arithmetic.md §5): M = a·2^e2, e2 = 2OF − IF + 2 >= 0,
// Q = isqrt(M), sticky = (Q² ≠ M), round_shift_sticky(Q, 1), saturate. Combinational,
// unsigned in and out.
module fx_sqrt #(
    parameter integer IW = 23, parameter integer IF = 20,
    parameter integer OW = 22, parameter integer OF = 20,
    parameter integer MODE = 2
) (
    input  wire [IW-1:0] a,
    output wire [OW-1:0] y
);
    localparam integer E2 = 2 * OF - IF + 2;
    localparam integer MW = ((IW + E2) % 2 == 0) ? (IW + E2) : (IW + E2 + 1);
    wire [MW-1:0] m = {{(MW - IW){1'b0}}, a} << E2;
    wire [MW/2-1:0] s;
    wire sq_exact;
    fx_isqrt #(.MW(MW)) u_sqrt (.m(m), .s(s), .exact(sq_exact));
    wire [MW/2-1:0] fl = {1'b0, s[MW/2-1:1]};
    wire up = (MODE == 1) ? s[0] : (MODE == 2) ? (s[0] & (!sq_exact | fl[0])) : 1'b0;
    wire [MW/2:0] v = {1'b0, fl} + {{(MW/2){1'b0}}, up};
    localparam integer VW = MW / 2 + 1;
    wire [VW+OW-1:0] ve = {{OW{1'b0}}, v};
    wire [VW+OW-1:0] max = {{VW{1'b0}}, {OW{1'b1}}};
    assign y = (ve > max) ? {OW{1'b1}} : ve[OW-1:0];
endmodule
