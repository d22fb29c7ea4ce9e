// Requantisation (docs/arithmetic.md §2-§4): drop the low SH bits of the exact integer v with
// rounding MODE (0 truncate = floor, 1 half-up, 2 half-even, on two's-complement bits), then
// saturate to the OW-bit output range (signed when OS = 1). Combinational.
module fx_requant #(
    parameter integer IW = 40,   // input width
    parameter integer IS = 1,    // input signed
    parameter integer SH = 16,   // dropped bits (0: none)
    parameter integer MODE = 2,  // rounding mode
    parameter integer OW = 18,   // output width
    parameter integer OS = 1     // output signed
) (
    input  wire [IW-1:0] v,
    output wire [OW-1:0] q
);
    // Working width: the input, a sign bit, a carry bit and the output's range.
    localparam integer XW = ((IW + 2) > (OW + 2)) ? (IW + 2) : (OW + 2);
    wire signed [XW-1:0] ve = (IS != 0) ? {{(XW - IW){v[IW-1]}}, v} : {{(XW - IW){1'b0}}, v};
    wire signed [XW-1:0] fl = ve >>> SH;                 // floor(v / 2^SH)
    wire up;
    generate
        if (SH == 0) begin : g_exact
            assign up = 1'b0;
        end else if (SH == 1) begin : g_one
            // rem = v[0], half = 1: a tie whenever v[0] = 1.
            assign up = (MODE == 1) ? v[0] : (MODE == 2) ? (v[0] & fl[0]) : 1'b0;
        end else begin : g_many
            wire g = v[SH-1];                             // rem >= half
            wire s = |v[SH-2:0];                          // rem > half, given g
            assign up = (MODE == 1) ? g : (MODE == 2) ? (g & (s | fl[0])) : 1'b0;
        end
    endgenerate
    wire signed [XW-1:0] r = fl + {{(XW - 1){1'b0}}, up};
    wire signed [XW-1:0] hi = (OS != 0) ? ({{(XW - 1){1'b0}}, 1'b1} <<< (OW - 1)) - 1
                                        : ({{(XW - 1){1'b0}}, 1'b1} <<< OW) - 1;
    wire signed [XW-1:0] lo = (OS != 0) ? -({{(XW - 1){1'b0}}, 1'b1} <<< (OW - 1)) : {XW{1'b0}};
    wire signed [XW-1:0] sat = (r > hi) ? hi : (r < lo) ? lo : r;
    assign q = sat[OW-1:0];
    // The bits above the output are sign copies after saturation (Verilator's unused rule
    // exempts names containing "unused").
    wire unused_top = ^sat[XW-1:OW];
endmodule
