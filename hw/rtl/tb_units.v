// One testbench for every unit (docs/rtl.md): +UNIT=<id> selects the unit, +IN/+OUT the
// stimulus and expected streams of a vector set (+NIN/+NOUT their lines), +CONST the set's
// frame.const.hex, +STREAM the expected stream's name for messages. Compile with
// +define+PARAMS="<params.vh>" (shadesim rtl params) and +define+FIELDS="<set>/fields.svh".
// Words of each lane are fed in order (a pure unit: the k-th input of a lane gives its k-th
// output); every output field is compared; the first mismatch is printed as
// "FAIL: <stream> line <n>: field <f>: expected <e>, got <g>", and the run ends with $fatal on
// any mismatch, a missing or extra word, or a timeout.
// Units: 1 normalizer, 2 znorm_level, 3 znorm_node, 4 diffuse, 5 specular, 6 pow (square and
// multiply), 7 lighting (with pow), 8 depth, 9 plane divider, 10 span interpolator.
`timescale 1ns/1ps
module tb_units;
`include `PARAMS
`include `FIELDS
    localparam integer MAXW = 1 << 15;
    localparam integer WB = 640;
    localparam integer NW = P_NORMAL_W;
    reg [WB-1:0] imem [0:MAXW-1];
    reg [WB-1:0] omem [0:MAXW-1];
    reg [WB-1:0] cmem [0:0];
    reg [WB-1:0] iw, ow, cw;
    reg [1023:0] in_file, out_file, const_file, stream;
    integer unit, nin, nout, errors, words, lane, ip, op, gap, idle_c, ii, li, nlanes;
    reg clk = 1'b0, rst = 1'b1;
    always #5 clk = ~clk;

`define FLD(w, S) w[S``_LSB +: S``_W]

    // ---- frame constants
    wire [3*NW-1:0] k_l = {`FLD(cw, FRAME_CONST_LX), `FLD(cw, FRAME_CONST_LY), `FLD(cw, FRAME_CONST_LZ)};
    wire [3*NW-1:0] k_h = {`FLD(cw, FRAME_CONST_HX), `FLD(cw, FRAME_CONST_HY), `FLD(cw, FRAME_CONST_HZ)};
    wire [3*P_COLOR_W-1:0] k_kd = {`FLD(cw, FRAME_CONST_KD_R), `FLD(cw, FRAME_CONST_KD_G), `FLD(cw, FRAME_CONST_KD_B)};
    wire [3*P_COLOR_W-1:0] k_ks = {`FLD(cw, FRAME_CONST_KS_R), `FLD(cw, FRAME_CONST_KS_G), `FLD(cw, FRAME_CONST_KS_B)};
    wire [3*P_ACCUM_W-1:0] k_amb = {`FLD(cw, FRAME_CONST_AMB_R), `FLD(cw, FRAME_CONST_AMB_G), `FLD(cw, FRAME_CONST_AMB_B)};

    // ---- DUT inputs (driven on the falling edge)
    reg v_in = 1'b0;
    reg [3*NW-1:0] d_n, d_r;
    reg [3:0] d_k;
    reg [P_DOT_W-1:0] d_c;
    reg [P_ZZ_W-1:0] d_z;
    reg [P_ZR_W-1:0] d_w;
    reg [P_POWIN_W-1:0] d_x;
    reg [P_POW_NB-1:0] d_pn;
    reg [P_DEPTH_W-1:0] d_depth;
    reg [P_DEPTH_W:0] d_stored;
    reg [P_DIV_NW-1:0] d_num;
    reg [P_DIV_DW-1:0] d_den;
    wire sel1 = v_in && unit == 1, sel2 = v_in && unit == 2, sel3 = v_in && unit == 3,
         sel4 = v_in && unit == 4, sel5 = v_in && unit == 5, sel6 = v_in && unit == 6,
         sel7 = v_in && unit == 7, sel8 = v_in && unit == 8, sel9 = v_in && unit == 9;

    wire o1, o2, o3, o4, o5, o6, o7, o8, o9;
    wire [3*NW-1:0] q1, q3;
    normalizer #(.NW(NW), .NF(P_NORMAL_F), .L2W(P_LEN2_W), .L2F(P_LEN2_F), .RW(P_RSQRT_W),
                 .RF(P_RSQRT_F), .MODE(P_RND_NORMALIZE), .LAT(P_LAT_NORM))
        u1 (.clk(clk), .rst(rst), .in_valid(sel1), .in_n(d_n), .out_valid(o1), .out_n(q1));
    wire [P_ZZ_W-1:0] q2z;
    wire [P_ZR_W-1:0] q2r;
    wire q2e;
    znorm_level #(.DW(P_DOT_W), .DF(P_DOT_F), .ZW(P_ZZ_W), .ZF(P_ZZ_F), .RW(P_ZR_W),
                  .RF(P_ZR_F), .MODE(P_RND_NORMALIZE), .LAT(P_LAT_ZLEVEL))
        u2 (.clk(clk), .rst(rst), .in_valid(sel2), .in_k(d_k), .in_c(d_c), .in_z(d_z),
            .two_eps(`FLD(cw, FRAME_CONST_TWO_EPS)), .out_valid(o2), .out_z(q2z),
            .out_recip(q2r), .out_reached(q2e));
    znorm_node #(.NW(NW), .RW(P_ZR_W), .RF(P_ZR_F), .MODE(P_RND_NORMALIZE), .LAT(P_LAT_ZNODE))
        u3 (.clk(clk), .rst(rst), .in_valid(sel3), .in_l(d_n), .in_r(d_r), .in_w(d_w),
            .out_valid(o3), .out_n(q3));
    wire [P_DOT_W-1:0] q4d;
    wire [3*P_ACCUM_W-1:0] q4a;
    diffuse #(.NW(NW), .NF(P_NORMAL_F), .DW(P_DOT_W), .DF(P_DOT_F), .CW(P_COLOR_W),
              .CF(P_COLOR_F), .AW(P_ACCUM_W), .AF(P_ACCUM_F), .MODE(P_RND_LIGHTING),
              .LAT(P_LAT_LIGHT))
        u4 (.clk(clk), .rst(rst), .in_valid(sel4), .in_n(d_n), .l(k_l), .kd(k_kd), .amb(k_amb),
            .out_valid(o4), .out_d(q4d), .out_a(q4a));
    wire [P_DOT_F:0] q5x;
    wire q5s;
    specular #(.NW(NW), .NF(P_NORMAL_F), .DW(P_DOT_W), .DF(P_DOT_F), .MODE(P_RND_LIGHTING),
               .LAT(P_LAT_LIGHT))
        u5 (.clk(clk), .rst(rst), .in_valid(sel5), .in_n(d_n), .h(k_h),
            .skip_en(`FLD(cw, FRAME_CONST_SKIP)), .skip_below(`FLD(cw, FRAME_CONST_SKIP_BELOW)),
            .out_valid(o5), .out_x(q5x), .out_skip(q5s));
    wire [P_POW_W-1:0] q6;
    pow_sqmul #(.XF(P_DOT_F), .PW(P_POW_W), .PF(P_POW_F), .NB(P_POW_NB), .WMAX(P_POW_WMAX),
                .MODE(P_RND_LIGHTING), .LAT(P_LAT_POWU))
        u6 (.clk(clk), .rst(rst), .in_valid(sel6), .in_x(d_x), .in_n(d_pn), .out_valid(o6),
            .out_p(q6));
    wire [23:0] q7c;
    wire q7p;
    lighting #(.NW(NW), .NF(P_NORMAL_F), .DW(P_DOT_W), .DF(P_DOT_F), .CW(P_COLOR_W),
               .CF(P_COLOR_F), .AW(P_ACCUM_W), .AF(P_ACCUM_F), .PW(P_POW_W), .PF(P_POW_F),
               .NB(P_POW_NB), .WMAX(P_POW_WMAX), .MODE(P_RND_LIGHTING), .OMODE(P_RND_OUTPUT),
               .LAT(P_LAT_LIGHT + P_LAT_POWU))
        u7 (.clk(clk), .rst(rst), .in_valid(sel7), .in_n(d_n), .l(k_l), .h(k_h), .kd(k_kd),
            .ks(k_ks), .amb(k_amb), .skip_en(`FLD(cw, FRAME_CONST_SKIP)),
            .skip_below(`FLD(cw, FRAME_CONST_SKIP_BELOW)),
            .accum_255(`FLD(cw, FRAME_CONST_ACCUM_255)), .n(`FLD(cw, FRAME_CONST_N)),
            .out_valid(o7), .out_rgb(q7c), .out_pow(q7p));
    wire q8;
    depth_test #(.ZW(P_DEPTH_W), .LAT(P_LAT_DEPTHU))
        u8 (.clk(clk), .rst(rst), .in_valid(sel8), .in_z(d_depth), .stored(d_stored),
            .out_valid(o8), .out_write(q8));
    wire [63:0] q9;
    plane_div #(.NW(P_DIV_NW), .DW(P_DIV_DW), .MODE(P_RND_SETUP), .LAT(P_LAT_SETUP))
        u9 (.clk(clk), .rst(rst), .in_valid(sel9), .in_num(d_num), .in_den(d_den),
            .out_valid(o9), .out_q(q9));

    // ---- span interpolator: depth, three colour and three normal channels
    reg s_load = 1'b0;
    reg [63:0] s_start [0:3];
    reg [63:0] s_gx [0:3];
    reg [15:0] s_count;
    wire [6:0] s_idle, s_v;
    wire [P_DEPTH_W-1:0] s_z;
    wire [7:0] s_c [1:3];
    wire [NW-1:0] s_n [1:3];
    span_interp #(.ACC_W(64), .SHIFT(P_G), .MODE(P_RND_INTERP), .OW(P_DEPTH_W), .OS(0))
        u_z (.clk(clk), .rst(rst), .start_valid(s_load), .start(s_start[0]), .gx(s_gx[0]),
             .count(s_count), .idle(s_idle[0]), .out_valid(s_v[0]), .out_value(s_z));
    genvar gc;
    generate
        for (gc = 1; gc < 4; gc = gc + 1) begin : g_ch
            span_interp #(.ACC_W(64), .SHIFT(P_G + P_COLOR_F), .MODE(P_RND_INTERP), .OW(8), .OS(0))
                u_c (.clk(clk), .rst(rst), .start_valid(s_load), .start(s_start[gc]),
                     .gx(s_gx[gc]), .count(s_count), .idle(s_idle[gc]), .out_valid(s_v[gc]),
                     .out_value(s_c[gc]));
            span_interp #(.ACC_W(64), .SHIFT(P_G), .MODE(P_RND_INTERP), .OW(NW), .OS(1))
                u_n (.clk(clk), .rst(rst), .start_valid(s_load), .start(s_start[gc]),
                     .gx(s_gx[gc]), .count(s_count), .idle(s_idle[gc+3]), .out_valid(s_v[gc+3]),
                     .out_value(s_n[gc]));
        end
    endgenerate

    // ---- comparison
    task chk(input [255:0] name, input [127:0] expv, input [127:0] got);
        begin
            if (expv !== got) begin
                if (errors == 0)
                    $display("FAIL: %0s line %0d: field %0s: expected %0d, got %0d", stream,
                             op + 1, name, expv, got);
                errors = errors + 1;
            end
        end
    endtask

    function integer lane_in(input integer i);
        lane_in = imem[i][IN_LANE_LSB +: 4];
    endfunction
    function integer lane_out(input integer i);
        lane_out = omem[i][OUT_LANE_LSB +: 4];
    endfunction
    // The next index at or after i of lane li (li < 0: any lane), or the count.
    function integer next_in(input integer i);
        integer j;
        begin
            j = i;
            while (j < nin && li >= 0 && lane_in(j) != li) j = j + 1;
            next_in = j;
        end
    endfunction
    function integer next_out(input integer i);
        integer j;
        begin
            j = i;
            while (j < nout && li >= 0 && lane_out(j) != li) j = j + 1;
            next_out = j;
        end
    endfunction

    // The lane field's offset is the top of each word: width − 4.
    integer IN_LANE_LSB, OUT_LANE_LSB;
    reg [P_DEPTH_W:0] zbuf [0:65535];
    reg [15:0] px, py;

    task drive(input integer i);
        begin
            iw = imem[i];
            case (unit)
                1: d_n = {`FLD(iw, NORMALIZER_IN_NX), `FLD(iw, NORMALIZER_IN_NY), `FLD(iw, NORMALIZER_IN_NZ)};
                2: begin d_k = `FLD(iw, ZNORM_LEVEL_IN_K); d_c = `FLD(iw, ZNORM_LEVEL_IN_C); d_z = `FLD(iw, ZNORM_LEVEL_IN_Z); end
                3: begin
                    d_n = {`FLD(iw, ZNORM_NODE_IN_NLX), `FLD(iw, ZNORM_NODE_IN_NLY), `FLD(iw, ZNORM_NODE_IN_NLZ)};
                    d_r = {`FLD(iw, ZNORM_NODE_IN_NRX), `FLD(iw, ZNORM_NODE_IN_NRY), `FLD(iw, ZNORM_NODE_IN_NRZ)};
                    d_w = `FLD(iw, ZNORM_NODE_IN_W);
                end
                4, 5, 7: d_n = {`FLD(iw, LIGHTING_IN_NX), `FLD(iw, LIGHTING_IN_NY), `FLD(iw, LIGHTING_IN_NZ)};
                6: begin d_x = `FLD(iw, POW_IN_XIN); d_pn = `FLD(iw, POW_IN_N); end
                8: begin
                    d_depth = `FLD(iw, DEPTH_IN_Z);
                    px = `FLD(iw, DEPTH_IN_X); py = `FLD(iw, DEPTH_IN_Y);
                    d_stored = zbuf[{py[7:0], px[7:0]}];
                end
                9: begin d_num = `FLD(iw, DIV_IN_NUM); d_den = `FLD(iw, DIV_IN_DEN); end
                default: ;
            endcase
        end
    endtask

    // Inputs issued, in order: the k-th output of a lane answers the k-th issued input.
    integer issued [0:MAXW-1];
    integer nis, nck;
    // Does output word o answer input word i? Units whose words carry a pixel match on
    // (tri, x, y); the others answer every input.
    function answered(input integer i, input integer o);
        reg [WB-1:0] a, b;
        begin
            a = imem[i];
            b = omem[o];
            if (o >= nout) answered = 1'b0;
            else if (unit == 1)
                answered = `FLD(a, NORMALIZER_IN_TRI) == `FLD(b, NORMALIZER_OUT_TRI) &&
                           `FLD(a, NORMALIZER_IN_X) == `FLD(b, NORMALIZER_OUT_X) &&
                           `FLD(a, NORMALIZER_IN_Y) == `FLD(b, NORMALIZER_OUT_Y);
            else answered = 1'b1;
        end
    endfunction

    task check(input integer i);
        begin
            ow = omem[i];
            iw = imem[issued[nck]];
            nck = nck + 1;
            case (unit)
                1: begin
                    chk("tri", `FLD(iw, NORMALIZER_IN_TRI), `FLD(ow, NORMALIZER_OUT_TRI));
                    chk("nx", `FLD(ow, NORMALIZER_OUT_NX), q1[3*NW-1:2*NW]);
                    chk("ny", `FLD(ow, NORMALIZER_OUT_NY), q1[2*NW-1:NW]);
                    chk("nz", `FLD(ow, NORMALIZER_OUT_NZ), q1[NW-1:0]);
                end
                2: begin
                    chk("z_next", `FLD(ow, ZNORM_LEVEL_OUT_Z_NEXT), q2z);
                    chk("recip", `FLD(ow, ZNORM_LEVEL_OUT_RECIP), q2r);
                    chk("reached", `FLD(ow, ZNORM_LEVEL_OUT_REACHED), q2e);
                end
                3: begin
                    chk("nx", `FLD(ow, ZNORM_NODE_OUT_NX), q3[3*NW-1:2*NW]);
                    chk("ny", `FLD(ow, ZNORM_NODE_OUT_NY), q3[2*NW-1:NW]);
                    chk("nz", `FLD(ow, ZNORM_NODE_OUT_NZ), q3[NW-1:0]);
                end
                4: begin
                    chk("d", `FLD(ow, DIFFUSE_OUT_D), q4d);
                    chk("ar", `FLD(ow, DIFFUSE_OUT_AR), q4a[3*P_ACCUM_W-1:2*P_ACCUM_W]);
                    chk("ag", `FLD(ow, DIFFUSE_OUT_AG), q4a[2*P_ACCUM_W-1:P_ACCUM_W]);
                    chk("ab", `FLD(ow, DIFFUSE_OUT_AB), q4a[P_ACCUM_W-1:0]);
                end
                5: begin
                    chk("xin", `FLD(ow, SPECULAR_OUT_XIN), q5x);
                    chk("skip", `FLD(ow, SPECULAR_OUT_SKIP), q5s);
                end
                6: chk("p", `FLD(ow, POW_OUT_P), q6);
                7: begin
                    chk("tri", `FLD(iw, LIGHTING_IN_TRI), `FLD(ow, LIGHTING_OUT_TRI));
                    chk("r", `FLD(ow, LIGHTING_OUT_R), q7c[23:16]);
                    chk("g", `FLD(ow, LIGHTING_OUT_G), q7c[15:8]);
                    chk("b", `FLD(ow, LIGHTING_OUT_B), q7c[7:0]);
                    chk("pow", `FLD(ow, LIGHTING_OUT_POW), q7p);
                end
                8: begin
                    chk("tri", `FLD(iw, DEPTH_IN_TRI), `FLD(ow, DEPTH_OUT_TRI));
                    chk("write", `FLD(ow, DEPTH_OUT_WRITE), q8);
                    if (q8) zbuf[{py[7:0], px[7:0]}] = {1'b0, d_depth};
                end
                9: chk("q", `FLD(ow, DIV_OUT_Q), q9);
                default: ;
            endcase
        end
    endtask

    function out_valid(input integer u);
        case (u)
            1: out_valid = o1; 2: out_valid = o2; 3: out_valid = o3; 4: out_valid = o4;
            5: out_valid = o5; 6: out_valid = o6; 7: out_valid = o7; 8: out_valid = o8;
            9: out_valid = o9; default: out_valid = 1'b0;
        endcase
    endfunction

    function integer interval(input integer u);
        case (u)
            1: interval = P_II_NORM; 2: interval = P_II_ZLEVEL; 3: interval = P_II_ZNODE;
            4, 5: interval = P_II_LIGHT; 6: interval = P_II_POWU; 7: interval = P_II_POWU;
            8: interval = P_LAT_DEPTHU + 1;  // one fragment at a time: the buffer is read at issue
            9: interval = P_II_SETUP; default: interval = 1;
        endcase
    endfunction

    // One lane of a pure unit: inputs at the unit's interval, outputs compared as they come.
    task run_lane;
        begin
            ip = next_in(0);
            op = next_out(0);
            nis = 0;
            nck = 0;
            gap = 0;
            idle_c = 0;
            while (ip < nin || nck < nis) begin
                @(negedge clk);
                if (out_valid(unit)) begin
                    if (!answered(issued[nck], op)) begin
                        // An input the set records no output for (a z-recurrence span end
                        // normalised for the plan, not for a pixel): nothing to compare.
                        nck = nck + 1;
                    end else begin
                        check(op);
                        words = words + 1;
                        op = next_out(op + 1);
                    end
                    idle_c = 0;
                end else begin
                    idle_c = idle_c + 1;
                    if (idle_c > 10000) begin
                        $display("FAIL: %0s line %0d: no output word (timeout; lane %0d)", stream, op + 1, li);
                        $fatal(1);
                    end
                end
                if (ip < nin && gap == 0) begin
                    drive(ip);
                    issued[nis] = ip;
                    nis = nis + 1;
                    v_in = 1'b1;
                    ip = next_in(ip + 1);
                    gap = interval(unit) - 1;
                end else begin
                    v_in = 1'b0;
                    if (gap > 0) gap = gap - 1;
                end
            end
            @(negedge clk) v_in = 1'b0;
        end
    endtask

    // One lane of the span interpolator: a span at a time, its pixels compared in order.
    integer xl, xr, cnt, cls, flags, k;
    task run_interp_lane;
        begin
            ip = next_in(0);
            op = next_out(0);
            while (ip < nin) begin
                iw = imem[ip];
                xl = $signed(`FLD(iw, INTERPOLATOR_IN_XL));
                xr = $signed(`FLD(iw, INTERPOLATOR_IN_XR));
                cls = `FLD(iw, INTERPOLATOR_IN_CLASS);
                cnt = (xr >= xl) ? (xr - xl + 1) : 0;
                s_start[0] = `FLD(iw, INTERPOLATOR_IN_START0); s_gx[0] = `FLD(iw, INTERPOLATOR_IN_GX0);
                s_start[1] = `FLD(iw, INTERPOLATOR_IN_START1); s_gx[1] = `FLD(iw, INTERPOLATOR_IN_GX1);
                s_start[2] = `FLD(iw, INTERPOLATOR_IN_START2); s_gx[2] = `FLD(iw, INTERPOLATOR_IN_GX2);
                s_start[3] = `FLD(iw, INTERPOLATOR_IN_START3); s_gx[3] = `FLD(iw, INTERPOLATOR_IN_GX3);
                s_count = cnt[15:0];
                if (cnt != 0) begin
                    @(negedge clk) s_load = 1'b1;
                    @(negedge clk) s_load = 1'b0;
                    k = 0;
                    idle_c = 0;
                    while (k < cnt) begin
                        @(negedge clk);
                        if (s_v[0]) begin
                            if (op >= nout) begin
                                $display("FAIL: %0s: more output words than expected", stream);
                                $fatal(1);
                            end
                            ow = omem[op];
                            flags = `FLD(ow, INTERPOLATOR_OUT_FLAGS);
                            chk("tri", `FLD(iw, INTERPOLATOR_IN_TRI), `FLD(ow, INTERPOLATOR_OUT_TRI));
                            chk("x", xl + k, `FLD(ow, INTERPOLATOR_OUT_X));
                            chk("y", `FLD(iw, INTERPOLATOR_IN_Y), `FLD(ow, INTERPOLATOR_OUT_Y));
                            chk("z", `FLD(ow, INTERPOLATOR_OUT_Z), s_z);
                            if (cls == 1) begin
                                chk("r", `FLD(ow, INTERPOLATOR_OUT_R), s_c[1]);
                                chk("g", `FLD(ow, INTERPOLATOR_OUT_G), s_c[2]);
                                chk("b", `FLD(ow, INTERPOLATOR_OUT_B), s_c[3]);
                            end
                            if (cls == 2 && flags[0]) begin
                                chk("nx", `FLD(ow, INTERPOLATOR_OUT_NX), s_n[1]);
                                chk("ny", `FLD(ow, INTERPOLATOR_OUT_NY), s_n[2]);
                                chk("nz", `FLD(ow, INTERPOLATOR_OUT_NZ), s_n[3]);
                            end
                            words = words + 1;
                            op = next_out(op + 1);
                            k = k + 1;
                        end else begin
                            idle_c = idle_c + 1;
                            if (idle_c > 100) begin
                                $display("FAIL: %0s line %0d: no output word (timeout)", stream, op + 1);
                                $fatal(1);
                            end
                        end
                    end
                end
                ip = next_in(ip + 1);
            end
        end
    endtask

    initial begin
        if (!$value$plusargs("UNIT=%d", unit) || !$value$plusargs("IN=%s", in_file) ||
            !$value$plusargs("OUT=%s", out_file) || !$value$plusargs("NIN=%d", nin) ||
            !$value$plusargs("NOUT=%d", nout) || !$value$plusargs("CONST=%s", const_file) ||
            !$value$plusargs("STREAM=%s", stream)) begin
            $display("FAIL: need +UNIT= +IN= +OUT= +NIN= +NOUT= +CONST= +STREAM=");
            $fatal(1);
        end
        if (nin > MAXW || nout > MAXW) begin
            $display("FAIL: %0s: more than %0d words", stream, MAXW);
            $fatal(1);
        end
        if (nin > 0) $readmemh(in_file, imem, 0, nin - 1);
        if (nout > 0) $readmemh(out_file, omem, 0, nout - 1);
        $readmemh(const_file, cmem, 0, 0);
        cw = cmem[0];
        if (`FLD(cw, FRAME_CONST_MODEL) != 0 && (unit == 5 || unit == 7)) begin
            $display("FAIL: %0s: the RTL specular stage is Blinn only; this set uses Phong", stream);
            $fatal(1);
        end
        case (unit)
            1: begin IN_LANE_LSB = NORMALIZER_IN_WIDTH - 4; OUT_LANE_LSB = NORMALIZER_OUT_WIDTH - 4; end
            2: begin IN_LANE_LSB = ZNORM_LEVEL_IN_WIDTH - 4; OUT_LANE_LSB = ZNORM_LEVEL_OUT_WIDTH - 4; end
            3: begin IN_LANE_LSB = ZNORM_NODE_IN_WIDTH - 4; OUT_LANE_LSB = ZNORM_NODE_OUT_WIDTH - 4; end
            4, 5, 7: begin IN_LANE_LSB = LIGHTING_IN_WIDTH - 4; OUT_LANE_LSB = LIGHTING_OUT_WIDTH - 4; end
            6: begin IN_LANE_LSB = POW_IN_WIDTH - 4; OUT_LANE_LSB = POW_OUT_WIDTH - 4; end
            8: begin IN_LANE_LSB = DEPTH_IN_WIDTH - 4; OUT_LANE_LSB = DEPTH_OUT_WIDTH - 4; end
            9: begin IN_LANE_LSB = DIV_IN_WIDTH - 4; OUT_LANE_LSB = DIV_OUT_WIDTH - 4; end
            10: begin IN_LANE_LSB = INTERPOLATOR_IN_WIDTH - 4; OUT_LANE_LSB = INTERPOLATOR_OUT_WIDTH - 4; end
            default: begin
                $display("FAIL: unknown unit %0d", unit);
                $fatal(1);
            end
        endcase
        if (unit == 4) OUT_LANE_LSB = DIFFUSE_OUT_WIDTH - 4;
        if (unit == 5) OUT_LANE_LSB = SPECULAR_OUT_WIDTH - 4;
        for (ii = 0; ii < 65536; ii = ii + 1) zbuf[ii] = {1'b1, {P_DEPTH_W{1'b0}}};
        errors = 0;
        words = 0;
        repeat (2) @(negedge clk);
        rst = 1'b0;
        // The depth unit shares one buffer: its words are taken in stream order.
        nlanes = (unit == 8) ? 1 : 16;
        for (lane = 0; lane < nlanes; lane = lane + 1) begin
            li = (unit == 8) ? -1 : lane;
            if (unit == 10) run_interp_lane;
            else run_lane;
        end
        if (words != nout) begin
            $display("FAIL: %0s: %0d output words compared, %0d expected", stream, words, nout);
            $fatal(1);
        end
        if (errors != 0) begin
            $display("FAIL: %0s: %0d field mismatches over %0d words", stream, errors, nout);
            $fatal(1);
        end
        $display("PASS: %0s: %0d words equal", stream, nout);
        $finish;
    end
endmodule
