// Pixel lighting with its pow unit (src/shade/datapath.rs `pixel_color`, Blinn): diffuse and
// specular stages, x^n (square-and-multiply), then per channel v = (amb + kd·d) + round(ks·Ii·p)
// (zero when the pow is skipped), clamped to [0, 255.0] and rounded to 8 bits with the output
// rounding OMODE. pow_used = not skipped. Pipelined: LAT (>= 3) cycles in all.
module lighting #(
    parameter integer NW = 18, parameter integer NF = 16,
    parameter integer DW = 18, parameter integer DF = 16,
    parameter integer CW = 16, parameter integer CF = 8,
    parameter integer AW = 18, parameter integer AF = 8,
    parameter integer PW = 17, parameter integer PF = 16,
    parameter integer NB = 20, parameter integer WMAX = 37,
    parameter integer MODE = 2, parameter integer OMODE = 2,
    parameter integer LAT = 11
) (
    input  wire            clk,
    input  wire            rst,
    input  wire            in_valid,
    input  wire [3*NW-1:0] in_n,
    input  wire [3*NW-1:0] l,
    input  wire [3*NW-1:0] h,
    input  wire [3*CW-1:0] kd,
    input  wire [3*CW-1:0] ks,
    input  wire [3*AW-1:0] amb,
    input  wire            skip_en,
    input  wire [DF:0]     skip_below,
    input  wire [AW-1:0]   accum_255,
    input  wire [NB-1:0]   n,
    output wire            out_valid,
    output wire [23:0]     out_rgb,
    output wire            out_pow
);
    wire dv, sv, pv;
    wire [DW-1:0] d;
    wire [3*AW-1:0] t;
    diffuse #(.NW(NW), .NF(NF), .DW(DW), .DF(DF), .CW(CW), .CF(CF), .AW(AW), .AF(AF),
              .MODE(MODE), .LAT(2))
        u_diff (.clk(clk), .rst(rst), .in_valid(in_valid), .in_n(in_n), .l(l), .kd(kd),
                .amb(amb), .out_valid(dv), .out_d(d), .out_a(t));
    wire [DF:0] x;
    wire skip;
    specular #(.NW(NW), .NF(NF), .DW(DW), .DF(DF), .MODE(MODE), .LAT(1))
        u_spec (.clk(clk), .rst(rst), .in_valid(in_valid), .in_n(in_n), .h(h),
                .skip_en(skip_en), .skip_below(skip_below), .out_valid(sv), .out_x(x),
                .out_skip(skip));
    wire [PW-1:0] p;
    pow_sqmul #(.XF(DF), .PW(PW), .PF(PF), .NB(NB), .WMAX(WMAX), .MODE(MODE), .LAT(1))
        u_pow (.clk(clk), .rst(rst), .in_valid(sv), .in_x(x), .in_n(n), .out_valid(pv),
               .out_p(p));
    // The skip flag travels beside the pow unit.
    wire skip_d;
    wire unused_v;
    fx_pipe #(.W(1), .D(1)) u_skip (.clk(clk), .rst(rst), .in_valid(sv), .in_data(skip),
        .out_valid(unused_v), .out_data(skip_d));
    wire [23:0] rgb;
    genvar c;
    generate
        for (c = 0; c < 3; c = c + 1) begin : g_c
            wire [CW+PW-1:0] pr = ks[c*CW +: CW] * p;
            wire [AW-1:0] b;
            fx_requant #(.IW(CW + PW), .IS(0), .SH(CF + PF - AF), .MODE(MODE), .OW(AW), .OS(0))
                u_ks (.v(pr), .q(b));
            wire [AW-1:0] bb = skip_d ? {AW{1'b0}} : b;
            wire [AW:0] s = {1'b0, t[c*AW +: AW]} + {1'b0, bb};
            wire [AW-1:0] v = s[AW] ? {AW{1'b1}} : s[AW-1:0];
            wire [AW-1:0] vc = (v > accum_255) ? accum_255 : v;
            fx_requant #(.IW(AW), .IS(0), .SH(AF), .MODE(OMODE), .OW(8), .OS(0))
                u_out (.v(vc), .q(rgb[c*8 +: 8]));
        end
    endgenerate
    fx_pipe #(.W(25), .D(LAT - 2)) u_pipe (.clk(clk), .rst(rst), .in_valid(pv && dv),
        .in_data({rgb, !skip_d}), .out_valid(out_valid), .out_data({out_rgb, out_pow}));
    wire unused_d = ^d;
endmodule
