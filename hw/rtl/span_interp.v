// Span interpolator, one channel (docs/vectors.md, docs/pipeline.md §3): from a span's start
// accumulator V = start, one pixel per cycle for `count` pixels, out = saturate(round(V, SHIFT))
// into the OW-bit output format (signed when OS = 1), then V += gx. Rounding as
// docs/arithmetic.md §2 (fx_requant). A span is accepted when idle; its first pixel leaves
// on the next cycle.
module span_interp #(
    parameter integer ACC_W = 64,   // accumulator width (PLANE_W)
    parameter integer SHIFT = 16,   // dropped bits (G, or G + colour fraction bits)
    parameter integer MODE  = 2,    // rounding mode
    parameter integer OW    = 24,   // output width
    parameter integer OS    = 0     // output signed
) (
    input  wire             clk,
    input  wire             rst,
    input  wire             start_valid, // load a span (when idle)
    input  wire [ACC_W-1:0] start,
    input  wire [ACC_W-1:0] gx,
    input  wire [15:0]      count,       // pixels (0: none)
    output wire             idle,
    output reg              out_valid,
    output reg  [OW-1:0]    out_value
);
    reg [ACC_W-1:0] v;
    reg [ACC_W-1:0] step;
    reg [15:0] left;
    assign idle = (left == 16'd0);
    wire [OW-1:0] q;
    fx_requant #(.IW(ACC_W), .IS(1), .SH(SHIFT), .MODE(MODE), .OW(OW), .OS(OS))
        u_round (.v(v), .q(q));
    always @(posedge clk) begin
        if (rst) begin
            left <= 16'd0;
            out_valid <= 1'b0;
        end else begin
            out_valid <= 1'b0;
            if (left != 16'd0) begin
                out_valid <= 1'b1;
                out_value <= q;
                v <= v + step;
                left <= left - 16'd1;
            end else if (start_valid) begin
                v <= start;
                step <= gx;
                left <= count;
            end
        end
    end
endmodule
