// Setup's plane divider (src/shade/plane.rs, div_round in docs/arithmetic.md §2): q = the
// setup-rounded quotient num / den (den > 0) — floor quotient and remainder in [0, den);
// truncate q, half-up q + (2rem >= den), half-even q + (2rem > den or (2rem = den and q
// odd)) — saturated to the 64-bit plane register. Pipelined: LAT cycles.
module plane_div #(
    parameter integer NW = 83,     // numerator width (signed)
    parameter integer DW = 41,     // divisor width (unsigned)
    parameter integer MODE = 2,
    parameter integer LAT = 8
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          in_valid,
    input  wire [NW-1:0] in_num,
    input  wire [DW-1:0] in_den,
    output wire          out_valid,
    output wire [63:0]   out_q
);
    wire neg = in_num[NW-1];
    wire [NW-1:0] mag = neg ? (~in_num + 1'b1) : in_num;
    wire [NW-1:0] q0;
    wire [DW-1:0] r0;
    fx_udiv #(.NW(NW), .DW(DW)) u_div (.n(mag), .d(in_den), .q(q0), .r(r0));
    wire rz = (r0 == {DW{1'b0}});
    // Floor of a negative quotient: −q0 − 1 with remainder den − r0 (unless exact).
    wire signed [NW:0] qf = neg ? (rz ? -$signed({1'b0, q0}) : -$signed({1'b0, q0}) - 1)
                                : $signed({1'b0, q0});
    wire [DW-1:0] rem = (neg && !rz) ? (in_den - r0) : r0;
    wire [DW:0] twice = {rem, 1'b0};
    wire [DW:0] dd = {1'b0, in_den};
    wire up = (MODE == 1) ? (twice >= dd) : (MODE == 2) ? ((twice > dd) || ((twice == dd) && qf[0])) : 1'b0;
    wire signed [NW+1:0] q = {qf[NW], qf} + {{(NW + 1){1'b0}}, up};
    wire signed [NW+1:0] hi = {{(NW - 61){1'b0}}, {63{1'b1}}};
    wire signed [NW+1:0] lo = ~hi;
    wire signed [NW+1:0] qs = (q > hi) ? hi : (q < lo) ? lo : q;
    wire unused_qs = ^qs[NW+1:64];
    fx_pipe #(.W(64), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data(qs[63:0]), .out_valid(out_valid), .out_data(out_q));
endmodule
