// Span interpolator, one channel (docs/vectors.md, docs/pipeline.md §3): from a span's start
// accumulator V = start, one pixel per cycle for `count` pixels, out = saturate(round(V, SHIFT),
// LO, HI), then V += gx. Rounding as docs/arithmetic.md §2: 0 truncate (floor), 1 half-up,
// 2 half-even, on two's-complement bits. Synthesizable Verilog-2001.
module span_interp #(
    parameter integer ACC_W = 64,   // accumulator width (PLANE_W)
    parameter integer SHIFT = 16,   // dropped bits (G, or G + colour fraction bits)
    parameter integer MODE  = 2,    // rounding mode
    parameter integer OUT_W = 32,   // output width
    parameter signed [63:0] LO = 0, // saturation bounds (raw)
    parameter signed [63:0] HI = 0
) (
    input  wire                    clk,
    input  wire                    rst,
    input  wire                    start_valid, // load a span (when idle)
    input  wire signed [ACC_W-1:0] start,
    input  wire signed [ACC_W-1:0] gx,
    input  wire [31:0]             count,       // pixels (0: none)
    output wire                    idle,
    output reg                     out_valid,
    output reg  signed [OUT_W-1:0] out_value
);
    reg signed [ACC_W-1:0] v;
    reg signed [ACC_W-1:0] step;
    reg [31:0] left;
    assign idle = (left == 0);

    // Rounding of v by SHIFT bits.
    wire signed [ACC_W-1:0] q = v >>> SHIFT;                      // floor
    wire [ACC_W-1:0] rem = v - (q <<< SHIFT);                      // dropped bits, unsigned
    wire [ACC_W-1:0] half = (SHIFT == 0) ? 0 : ({{(ACC_W-1){1'b0}}, 1'b1} << (SHIFT - 1));
    wire up = (SHIFT == 0) ? 1'b0 :
              (MODE == 0) ? 1'b0 :
              (MODE == 1) ? (rem >= half) :
              ((rem > half) || ((rem == half) && q[0]));
    wire signed [ACC_W:0] r = {q[ACC_W-1], q} + up;
    wire signed [ACC_W:0] sat = (r < LO) ? LO : (r > HI) ? HI : r;

    always @(posedge clk) begin
        if (rst) begin
            left <= 0;
            out_valid <= 1'b0;
        end else begin
            out_valid <= 1'b0;
            if (left != 0) begin
                out_valid <= 1'b1;
                out_value <= sat[OUT_W-1:0];
                v <= v + step;
                left <= left - 1;
            end else if (start_valid) begin
                v <= start;
                step <= gx;
                left <= count;
            end
        end
    end
endmodule
