// Correctly rounded reciprocal square root (docs/arithmetic.md §5): raw = round(sqrt(2^(2OF+IF)
// / a)) with one guard bit and a sticky bit: M = floor(2^E / a), E = 2OF + IF + 2, Q = isqrt(M),
// sticky = not (2^E mod a = 0 and Q² = M), then round_shift_sticky(Q, 1) and saturate;
// a = 0 gives the output maximum. Combinational; unsigned in and out.
module fx_rsqrt #(
    parameter integer IW = 18, parameter integer IF = 16,
    parameter integer OW = 20, parameter integer OF = 16,
    parameter integer MODE = 2
) (
    input  wire [IW-1:0] a,
    output wire [OW-1:0] y
);
    localparam integer E = 2 * OF + IF + 2;
    localparam integer MW = ((E + 1) % 2 == 0) ? (E + 1) : (E + 2);
    wire [MW-1:0] num = {{(MW - 1){1'b0}}, 1'b1} << E;
    wire [MW-1:0] m;
    wire [IW-1:0] rem;
    fx_udiv #(.NW(MW), .DW(IW)) u_div (.n(num), .d(a), .q(m), .r(rem));
    wire [MW/2-1:0] s;
    wire sq_exact;
    fx_isqrt #(.MW(MW)) u_sqrt (.m(m), .s(s), .exact(sq_exact));
    wire sticky = !((rem == {IW{1'b0}}) && sq_exact);
    wire [MW/2-1:0] fl = {1'b0, s[MW/2-1:1]};
    wire up = (MODE == 1) ? s[0] : (MODE == 2) ? (s[0] & (sticky | fl[0])) : 1'b0;
    wire [MW/2:0] v = {1'b0, fl} + {{(MW/2){1'b0}}, up};
    localparam integer VW = MW / 2 + 1;
    wire [VW+OW-1:0] ve = {{OW{1'b0}}, v};
    wire [VW+OW-1:0] max = {{VW{1'b0}}, {OW{1'b1}}};
    assign y = (a == {IW{1'b0}} || ve > max) ? {OW{1'b1}} : ve[OW-1:0];
endmodule
