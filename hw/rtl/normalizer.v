// Exact normaliser (docs/pipeline.md, src/shade/datapath.rs `normalize_exact`): per pixel
// len2 = round(N·N) into the len2 format, r = rsqrt(len2) correctly rounded, out = round(N·r)
// into the normal format, all with the normalise rounding MODE and saturation. Pipelined:
// one vector a cycle, LAT cycles from in_valid to out_valid.
module normalizer #(
    parameter integer NW = 18, parameter integer NF = 16,   // normal sI.F
    parameter integer L2W = 18, parameter integer L2F = 16, // len2 uI.F
    parameter integer RW = 20, parameter integer RF = 16,   // rsqrt uI.F
    parameter integer MODE = 2,
    parameter integer LAT = 6
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    input  wire [3*NW-1:0] in_n,     // {x, y, z}
    output wire            out_valid,
    output wire [3*NW-1:0] out_n
);
    localparam integer PW = 2 * NW;
    wire signed [NW-1:0] x = in_n[3*NW-1:2*NW];
    wire signed [NW-1:0] y = in_n[2*NW-1:NW];
    wire signed [NW-1:0] z = in_n[NW-1:0];
    wire signed [PW+1:0] xx = x * x;
    wire signed [PW+1:0] yy = y * y;
    wire signed [PW+1:0] zz = z * z;
    wire signed [PW+1:0] sum = xx + yy + zz;
    wire [L2W-1:0] len2;
    fx_requant #(.IW(PW + 2), .IS(1), .SH(2 * NF - L2F), .MODE(MODE), .OW(L2W), .OS(0))
        u_len2 (.v(sum), .q(len2));
    wire [RW-1:0] r;
    fx_rsqrt #(.IW(L2W), .IF(L2F), .OW(RW), .OF(RF), .MODE(MODE)) u_rsqrt (.a(len2), .y(r));
    wire signed [RW:0] rs = {1'b0, r};
    wire signed [NW+RW:0] px = x * rs;
    wire signed [NW+RW:0] py = y * rs;
    wire signed [NW+RW:0] pz = z * rs;
    wire [NW-1:0] ux, uy, uz;
    fx_requant #(.IW(NW + RW + 1), .IS(1), .SH(RF), .MODE(MODE), .OW(NW), .OS(1))
        u_x (.v(px), .q(ux));
    fx_requant #(.IW(NW + RW + 1), .IS(1), .SH(RF), .MODE(MODE), .OW(NW), .OS(1))
        u_y (.v(py), .q(uy));
    fx_requant #(.IW(NW + RW + 1), .IS(1), .SH(RF), .MODE(MODE), .OW(NW), .OS(1))
        u_z (.v(pz), .q(uz));
    fx_pipe #(.W(3 * NW), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data({ux, uy, uz}), .out_valid(out_valid), .out_data(out_n));
endmodule
