// Three-term dot product (Dot3Unit): a·b exact at 2NF fraction bits, rounded once into the
// signed dot format with MODE and saturated. Combinational.
module fx_dot3 #(
    parameter integer NW = 18, parameter integer NF = 16,
    parameter integer DW = 18, parameter integer DF = 16,
    parameter integer MODE = 2
) (
    input  wire [3*NW-1:0] a,
    input  wire [3*NW-1:0] b,
    output wire [DW-1:0]   y
);
    localparam integer PW = 2 * NW + 2;
    wire signed [NW-1:0] a0 = a[2*NW +: NW], a1 = a[NW +: NW], a2 = a[0 +: NW];
    wire signed [NW-1:0] b0 = b[2*NW +: NW], b1 = b[NW +: NW], b2 = b[0 +: NW];
    wire signed [PW-1:0] p0 = a0 * b0;
    wire signed [PW-1:0] p1 = a1 * b1;
    wire signed [PW-1:0] p2 = a2 * b2;
    wire signed [PW-1:0] s = p0 + p1 + p2;
    fx_requant #(.IW(PW), .IS(1), .SH(2 * NF - DF), .MODE(MODE), .OW(DW), .OS(1))
        u_q (.v(s), .q(y));
endmodule
