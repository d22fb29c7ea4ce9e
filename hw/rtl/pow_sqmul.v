// Square-and-multiply power unit (src/fixed/pow.rs PowSquareMultiply), x in u1.XF, n a run-time
// exponent of NB bits: working fraction W(n) = clamp(PF + bits(n) + 1, XF, 62) as the model's
// default_work_frac; y = x, then for each bit of n below its leading one, MSB first,
// y = round(y·y) and, if the bit is set, y = round(y·x), each rounded into u1.W with MODE;
// finally y rounded into the pow format and saturated; n = 0 gives 1. The datapath is WMAX
// (= W of the largest n) bits wide: y is held as y_W·2^(WMAX−W), so each product is rounded
// at the run-time position WMAX + (WMAX − W) and the low bits stay zero. Fully unrolled:
// NB − 1 squarers and multipliers, pipelined over LAT cycles (one x a cycle).
module pow_sqmul #(
    parameter integer XF = 16,                      // input u1.XF
    parameter integer PW = 17, parameter integer PF = 16, // output uI.F
    parameter integer NB = 20,                      // exponent bits
    parameter integer WMAX = 37,                    // working fraction of the largest n
    parameter integer MODE = 2,
    parameter integer LAT = 8
) (
    input  wire          clk,
    input  wire          rst,
    input  wire          in_valid,
    input  wire [XF:0]   in_x,
    input  wire [NB-1:0] in_n,
    output wire          out_valid,
    output wire [PW-1:0] out_p
);
    localparam integer YW = WMAX + 1;               // u1.WMAX
    localparam integer QW = 2 * YW;                 // a product
    // bits(n) and n shifted so that its leading one is bit NB−1.
    reg [5:0] nbits;
    reg [NB-1:0] nn;
    integer i;
    always @(*) begin
        nbits = 6'd0;
        for (i = 0; i < NB; i = i + 1)
            if (in_n[i]) nbits = i[5:0] + 6'd1;
        nn = in_n << (NB[5:0] - nbits);
    end
    // W(n) and the alignment D = WMAX − W(n).
    wire [6:0] wraw = PF[6:0] + {1'b0, nbits} + 7'd1;
    wire [6:0] wn = (wraw < XF[6:0]) ? XF[6:0] : (wraw > 7'd62) ? 7'd62 : wraw;
    wire [6:0] dsh = WMAX[6:0] - wn;
    wire [6:0] rsh = WMAX[6:0] + dsh;               // rounding position of a product
    wire [XF:0] one = {1'b1, {XF{1'b0}}};
    wire [XF:0] a = (in_x > one) ? one : in_x;
    wire [YW-1:0] xw = {{(YW - XF - 1){1'b0}}, a} << (WMAX - XF);

    // round_shift of a non-negative product at run-time position s (s >= 1), then << dsh.
    function [YW-1:0] rnd;
        input [QW-1:0] p;
        input [6:0] s;
        input [6:0] d;
        reg [QW-1:0] q, mask;
        reg g, st, up;
        begin
            q = p >> s;
            g = p[s - 7'd1];
            mask = ({{(QW - 1){1'b0}}, 1'b1} << (s - 7'd1)) - 1;
            st = |(p & mask);
            up = (MODE == 1) ? g : (MODE == 2) ? (g & (st | q[0])) : 1'b0;
            q = (q + {{(QW - 1){1'b0}}, up}) << d;
            rnd = q[YW-1:0];
        end
    endfunction

    reg [YW-1:0] y [0:NB-1];
    reg [QW-1:0] sq [0:NB-2];
    reg [QW-1:0] mu [0:NB-2];
    reg [YW-1:0] ys [0:NB-2];
    integer k;
    always @(*) begin
        y[0] = xw;
        for (k = 0; k < NB - 1; k = k + 1) begin
            sq[k] = {{YW{1'b0}}, y[k]} * {{YW{1'b0}}, y[k]};
            ys[k] = rnd(sq[k], rsh, dsh);
            mu[k] = {{YW{1'b0}}, ys[k]} * {{YW{1'b0}}, xw};
            if (k + 1 >= nbits)
                y[k+1] = y[k];                      // past n's last bit
            else if (nn[NB-2-k])
                y[k+1] = rnd(mu[k], rsh, dsh);
            else
                y[k+1] = ys[k];
        end
    end
    wire [PW-1:0] pq;
    fx_requant #(.IW(YW), .IS(0), .SH(WMAX - PF), .MODE(MODE), .OW(PW), .OS(0))
        u_out (.v(y[NB-1]), .q(pq));
    wire [PW-1:0] pone = {{(PW - 1){1'b0}}, 1'b1} << PF;
    wire [PW-1:0] p = (nbits == 6'd0) ? pone : pq;
    fx_pipe #(.W(PW), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data(p), .out_valid(out_valid), .out_data(out_p));
endmodule
