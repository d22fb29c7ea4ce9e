// Depth test (LESS): a fragment passes when its depth is below the stored one; the stored
// word carries an empty flag above the depth bits (set: never written, every depth passes).
// The z-buffer memory is outside the unit. Pipelined: LAT cycles.
module depth_test #(
    parameter integer ZW = 24,
    parameter integer LAT = 2
) (
    input  wire        clk,
    input  wire        rst,
    input  wire        in_valid,
    input  wire [ZW-1:0] in_z,
    input  wire [ZW:0]   stored,    // {empty, depth}
    output wire        out_valid,
    output wire        out_write
);
    wire pass = stored[ZW] || (in_z < stored[ZW-1:0]);
    fx_pipe #(.W(1), .D(LAT)) u_pipe (.clk(clk), .rst(rst), .in_valid(in_valid),
        .in_data(pass), .out_valid(out_valid), .out_data(out_write));
endmodule
