//! The lighting model of SPEC §2 and the shading methods' shared definitions.
