// Specular stage before the pow unit (Blinn; src/shade/datapath.rs `light`): x = clamp(round(
// N·H), 0, 1) into the pow input u1.F (F = the dot format's fraction bits) and skip = the
// frame proves the pow term rounds to zero (x <= skip_below, when enabled). Lighting
// rounding MODE. Pipelined: LAT cycles.
module specular #(
    parameter integer NW = 18, parameter integer NF = 16,   // normal sI.F
    parameter integer DW = 18, parameter integer DF = 16,   // dot sI.F
    parameter integer MODE = 2,
    parameter integer LAT = 1
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    input  wire [3*NW-1:0] in_n,
    input  wire [3*NW-1:0] h,           // frame constants: half vector
    input  wire            skip_en,
    input  wire [DF:0]     skip_below,
    output wire            out_valid,
    output wire [DF:0]     out_x,       // u1.DF
    output wire            out_skip
);
    wire [DW-1:0] s;
    fx_dot3 #(.NW(NW), .NF(NF), .DW(DW), .DF(DF), .MODE(MODE)) u_dot (.a(in_n), .b(h), .y(s));
    wire signed [DW:0] se = {s[DW-1], s};
    wire signed [DW:0] one = {{DW{1'b0}}, 1'b1} <<< DF;
    wire signed [DW:0] xc = se[DW] ? {(DW + 1){1'b0}} : (se > one) ? one : se;
    wire [DF:0] x = xc[DF:0];
    wire unused_xc = ^xc[DW:DF+1];
    wire skip = skip_en && (x <= skip_below);
    fx_pipe #(.W(DF + 2), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data({x, skip}), .out_valid(out_valid), .out_data({out_x, out_skip}));
endmodule
