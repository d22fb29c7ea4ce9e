//! Image comparison (NMSE, PSNR, max error, differing pixels, heat-map) and image I/O.
