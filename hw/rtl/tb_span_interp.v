// Testbench: drives span_interp with a set's interpolator.in.hex (depth channel: start0, gx0,
// xl..xr) and compares every output word's z (and x, y) with interpolator.out.hex. Words of
// one lane in order: use a 1-lane set or the unit-level set. Field offsets come from the set's
// generated fields.svh (`+define+FIELDS="<set>/fields.svh"`); file names from plusargs
// +IN=<file> +OUT=<file> +NIN=<words> +NOUT=<words>.
`timescale 1ns/1ps
module tb_span_interp;
`include `FIELDS
    localparam integer IW = INTERPOLATOR_IN_WIDTH;
    localparam integer OW = INTERPOLATOR_OUT_WIDTH;
    localparam integer MAXW = 1 << 14;
    localparam integer ZW = INTERPOLATOR_OUT_Z_W;

    reg [IW-1:0] in_mem [0:MAXW-1];
    reg [OW-1:0] out_mem [0:MAXW-1];
    reg [1023:0] in_file, out_file;
    integer nin, nout, i, j, errors, xl, xr, y;
    reg clk = 0, rst = 1, start_valid = 0;
    reg signed [63:0] start, gx;
    reg [31:0] count;
    wire idle, out_valid;
    wire signed [ZW:0] z;

    span_interp #(.ACC_W(VEC_PLANE_W), .SHIFT(VEC_G_BITS), .MODE(VEC_ROUND_INTERP),
                  .OUT_W(ZW + 1), .LO(0), .HI(VEC_DEPTH_MAX))
        dut (.clk(clk), .rst(rst), .start_valid(start_valid), .start(start), .gx(gx),
             .count(count), .idle(idle), .out_valid(out_valid), .out_value(z));

    always #5 clk = ~clk;
    // A DUT that never answers must fail, not hang.
    initial begin
        #(64'd1000000000);
        $display("FAIL: timeout");
        $fatal(1);
    end

    function [63:0] field(input [IW-1:0] w, input integer lsb, input integer width);
        integer b;
        begin
            field = 0;
            for (b = 0; b < width; b = b + 1) field[b] = w[lsb + b];
        end
    endfunction
    function signed [63:0] sfield(input [IW-1:0] w, input integer lsb, input integer width);
        integer b;
        begin
            for (b = 0; b < 64; b = b + 1) sfield[b] = (b < width) ? w[lsb + b] : w[lsb + width - 1];
        end
    endfunction
    function [63:0] ofield(input [OW-1:0] w, input integer lsb, input integer width);
        integer b;
        begin
            ofield = 0;
            for (b = 0; b < width; b = b + 1) ofield[b] = w[lsb + b];
        end
    endfunction

    initial begin
        if (!$value$plusargs("IN=%s", in_file) || !$value$plusargs("OUT=%s", out_file) ||
            !$value$plusargs("NIN=%d", nin) || !$value$plusargs("NOUT=%d", nout)) begin
            $display("FAIL: need +IN= +OUT= +NIN= +NOUT=");
            $fatal(1);
        end
        $readmemh(in_file, in_mem, 0, nin - 1);
        $readmemh(out_file, out_mem, 0, nout - 1);
        errors = 0;
        j = 0;
        @(negedge clk) rst = 0;
        for (i = 0; i < nin; i = i + 1) begin
            start = sfield(in_mem[i], INTERPOLATOR_IN_START0_LSB, INTERPOLATOR_IN_START0_W);
            gx = sfield(in_mem[i], INTERPOLATOR_IN_GX0_LSB, INTERPOLATOR_IN_GX0_W);
            xl = sfield(in_mem[i], INTERPOLATOR_IN_XL_LSB, INTERPOLATOR_IN_XL_W);
            xr = sfield(in_mem[i], INTERPOLATOR_IN_XR_LSB, INTERPOLATOR_IN_XR_W);
            y = field(in_mem[i], INTERPOLATOR_IN_Y_LSB, INTERPOLATOR_IN_Y_W);
            count = (xr >= xl) ? (xr - xl + 1) : 0;
            if (count != 0) begin
                // Inputs change on the falling edge, away from the DUT's sampling edge.
                @(negedge clk) start_valid = 1;
                @(negedge clk) start_valid = 0;
                while (count != 0) begin
                    @(negedge clk);
                    if (out_valid) begin
                        if (j >= nout) begin
                            $display("FAIL: more output words than the %0d expected", nout);
                            $fatal(1);
                        end
                        if (z != ofield(out_mem[j], INTERPOLATOR_OUT_Z_LSB, ZW) ||
                            xl != ofield(out_mem[j], INTERPOLATOR_OUT_X_LSB, INTERPOLATOR_OUT_X_W) ||
                            y != ofield(out_mem[j], INTERPOLATOR_OUT_Y_LSB, INTERPOLATOR_OUT_Y_W)) begin
                            if (errors == 0)
                                $display("FAIL: %0s line %0d: field z: expected %0d, got %0d (x %0d y %0d)",
                                    out_file, j + 1, ofield(out_mem[j], INTERPOLATOR_OUT_Z_LSB, ZW),
                                    z, xl, y);
                            errors = errors + 1;
                        end
                        j = j + 1;
                        xl = xl + 1;
                        count = count - 1;
                    end
                end
            end
        end
        if (j != nout) begin
            $display("FAIL: %0d output words compared, %0d expected", j, nout);
            $fatal(1);
        end
        if (errors != 0) begin
            $display("FAIL: %0d of %0d words differ", errors, nout);
            $fatal(1);
        end
        $display("PASS: %0d spans, %0d words equal", nin, nout);
        $finish;
    end
endmodule
