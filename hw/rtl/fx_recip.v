// Correctly rounded reciprocal (docs/arithmetic.md §5): raw = div_round(2^(OF+IF), a) —
// floor quotient q, remainder rem; truncate q, half-up q + (2rem >= a), half-even q + (2rem > a
// or (2rem = a and q odd)); a = 0 and results above the range give the output maximum.
// Combinational, unsigned in and out.
module fx_recip #(
    parameter integer IW = 22, parameter integer IF = 20,
    parameter integer OW = 24, parameter integer OF = 20,
    parameter integer MODE = 2
) (
    input  wire [IW-1:0] a,
    output wire [OW-1:0] y
);
    localparam integer E = OF + IF;
    localparam integer NW = E + 1;
    wire [NW-1:0] num = {{(NW - 1){1'b0}}, 1'b1} << E;
    wire [NW-1:0] q;
    wire [IW-1:0] rem;
    fx_udiv #(.NW(NW), .DW(IW)) u_div (.n(num), .d(a), .q(q), .r(rem));
    wire [IW:0] twice = {rem, 1'b0};
    wire [IW:0] dd = {1'b0, a};
    wire up = (MODE == 1) ? (twice >= dd) : (MODE == 2) ? ((twice > dd) || ((twice == dd) && q[0])) : 1'b0;
    wire [NW:0] v = {1'b0, q} + {{NW{1'b0}}, up};
    wire [NW+OW:0] ve = {{OW{1'b0}}, v};
    wire [NW+OW:0] max = {{(NW + 1){1'b0}}, {OW{1'b1}}};
    assign y = (a == {IW{1'b0}} || ve > max) ? {OW{1'b1}} : ve[OW-1:0];
endmodule
