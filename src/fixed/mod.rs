//! Run-time fixed-point formats and the hardware arithmetic primitives built on them.
