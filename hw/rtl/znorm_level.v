// z-recurrence level unit (src/shade/znorm.rs): one step of the half-angle recurrence.
// k = 0: z_next = sqrt(2 + 2c) (c in the dot format); k >= 1: z_next = sqrt(2 + z_k) and
// recip = 1/z_k (correctly rounded, znorm_recip format); the sqrt argument is put in u3.F of
// znorm_z exactly (a left shift) and saturated; reached = (2 − z_next <= 2ε). Normalise
// rounding MODE. Pipelined: LAT cycles, a step a cycle.
module znorm_level #(
    parameter integer DW = 18, parameter integer DF = 16,   // dot sI.F
    parameter integer ZW = 22, parameter integer ZF = 20,   // znorm_z uI.F
    parameter integer RW = 24, parameter integer RF = 20,   // znorm_recip uI.F
    parameter integer MODE = 2,
    parameter integer LAT = 6
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          in_valid,
    input  wire [3:0]    in_k,
    input  wire [DW-1:0] in_c,
    input  wire [ZW-1:0] in_z,
    input  wire [ZW-1:0] two_eps,   // frame constant
    output wire          out_valid,
    output wire [ZW-1:0] out_z,
    output wire [RW-1:0] out_recip,
    output wire          out_reached
);
    localparam integer IW = ZF + 3;                       // u3.ZF
    localparam integer XW = (DW + ZF - DF + 2 > IW + 2) ? (DW + ZF - DF + 2) : (IW + 2);
    wire first = (in_k == 4'd0);
    // 2 + 2c at DF bits, then << (ZF − DF); 2 + z at ZF bits.
    wire signed [XW-1:0] c2 = {{(XW - DW){in_c[DW-1]}}, in_c} <<< 1;
    wire signed [XW-1:0] two_d = {{(XW - 1){1'b0}}, 1'b1} <<< (DF + 1);
    wire signed [XW-1:0] a0 = (two_d + c2) <<< (ZF - DF);
    wire signed [XW-1:0] a1 = ({{(XW - 1){1'b0}}, 1'b1} <<< (ZF + 1)) + {{(XW - ZW){1'b0}}, in_z};
    wire signed [XW-1:0] a = first ? a0 : a1;
    wire signed [XW-1:0] amax = ({{(XW - 1){1'b0}}, 1'b1} <<< IW) - 1;
    wire signed [XW-1:0] asat = (a < 0) ? {XW{1'b0}} : (a > amax) ? amax : a;
    wire [IW-1:0] arg = asat[IW-1:0];
    wire unused_arg = ^asat[XW-1:IW];
    wire [ZW-1:0] zn;
    fx_sqrt #(.IW(IW), .IF(ZF), .OW(ZW), .OF(ZF), .MODE(MODE)) u_sqrt (.a(arg), .y(zn));
    wire [RW-1:0] rc;
    fx_recip #(.IW(ZW), .IF(ZF), .OW(RW), .OF(RF), .MODE(MODE)) u_recip (.a(in_z), .y(rc));
    wire [RW-1:0] r = first ? {RW{1'b0}} : rc;
    wire signed [ZW+1:0] gap = ({{(ZW + 1){1'b0}}, 1'b1} <<< (ZF + 1)) - {2'b00, zn};
    wire signed [ZW+1:0] eps = {2'b00, two_eps};
    wire reached = (gap <= eps);
    fx_pipe #(.W(ZW + RW + 1), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data({zn, r, reached}), .out_valid(out_valid),
        .out_data({out_z, out_recip, out_reached}));
endmodule
