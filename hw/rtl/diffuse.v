// Diffuse stage of the pixel lighting (src/shade/datapath.rs `light`): d = max(0, round(N·L))
// into the dot format; per channel amb + round(kd·Ii·d) into the accumulator format (the add
// exact, saturating). Lighting rounding MODE. Pipelined: LAT cycles.
module diffuse #(
    parameter integer NW = 18, parameter integer NF = 16,   // normal sI.F
    parameter integer DW = 18, parameter integer DF = 16,   // dot sI.F
    parameter integer CW = 16, parameter integer CF = 8,    // colour uI.F
    parameter integer AW = 18, parameter integer AF = 8,    // accum uI.F
    parameter integer MODE = 2,
    parameter integer LAT = 1
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    input  wire [3*NW-1:0] in_n,     // {x, y, z}
    input  wire [3*NW-1:0] l,        // frame constants: light vector
    input  wire [3*CW-1:0] kd,       // kd·Ii {r, g, b}
    input  wire [3*AW-1:0] amb,      // ka·Ia {r, g, b}
    output wire            out_valid,
    output wire [DW-1:0]   out_d,
    output wire [3*AW-1:0] out_a     // {r, g, b}
);
    wire [DW-1:0] d;
    fx_dot3 #(.NW(NW), .NF(NF), .DW(DW), .DF(DF), .MODE(MODE)) u_dot (.a(in_n), .b(l), .y(d));
    wire [DW-1:0] dp = d[DW-1] ? {DW{1'b0}} : d;
    wire [3*AW-1:0] a;
    genvar c;
    generate
        for (c = 0; c < 3; c = c + 1) begin : g_c
            wire [CW+DW-1:0] p = kd[c*CW +: CW] * dp[DW-2:0];
            wire [AW-1:0] t;
            fx_requant #(.IW(CW + DW), .IS(0), .SH(CF + DF - AF), .MODE(MODE), .OW(AW), .OS(0))
                u_q (.v(p), .q(t));
            wire [AW:0] s = {1'b0, amb[c*AW +: AW]} + {1'b0, t};
            assign a[c*AW +: AW] = s[AW] ? {AW{1'b1}} : s[AW-1:0];
        end
    endgenerate
    fx_pipe #(.W(DW + 3 * AW), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data({dp, a}), .out_valid(out_valid), .out_data({out_d, out_a}));
endmodule
