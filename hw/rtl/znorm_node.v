// z-recurrence node unit (src/shade/znorm.rs `node`): N = (N_left + N_right)·w per component,
// the sum exact (one bit wider than the normal format), the product rounded once into the
// normal format with the normalise rounding MODE and saturated. Pipelined: LAT cycles.
module znorm_node #(
    parameter integer NW = 18,                              // normal width (sI.F)
    parameter integer RW = 24, parameter integer RF = 20,   // znorm_recip uI.F
    parameter integer MODE = 2,
    parameter integer LAT = 3
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    input  wire [3*NW-1:0] in_l,     // {x, y, z}
    input  wire [3*NW-1:0] in_r,
    input  wire [RW-1:0]   in_w,
    output wire            out_valid,
    output wire [3*NW-1:0] out_n
);
    localparam integer PW = NW + 1 + RW + 1;
    wire signed [RW:0] ws = {1'b0, in_w};
    wire [3*NW-1:0] res;
    genvar c;
    generate
        for (c = 0; c < 3; c = c + 1) begin : g_c
            wire signed [NW-1:0] l = in_l[c*NW +: NW];
            wire signed [NW-1:0] r = in_r[c*NW +: NW];
            wire signed [NW:0] s = {l[NW-1], l} + {r[NW-1], r};
            wire signed [PW-1:0] p = s * ws;
            fx_requant #(.IW(PW), .IS(1), .SH(RF), .MODE(MODE), .OW(NW), .OS(1))
                u_q (.v(p), .q(res[c*NW +: NW]));
        end
    endgenerate
    fx_pipe #(.W(3 * NW), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data(res), .out_valid(out_valid), .out_data(out_n));
endmodule
