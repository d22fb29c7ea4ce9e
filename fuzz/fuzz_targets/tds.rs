//! Fuzzes the tds loader: any input must give Ok(valid mesh) or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use shadesim::scene::load::{parse_mesh, MeshFormat};
use shadesim::scene::normals::{compute_normals, NormalWeighting};

fuzz_target!(|data: &[u8]| {
    if let Ok(l) = parse_mesh(data, MeshFormat::ThreeDs, "fuzz") {
        assert!(l.mesh.validate().is_ok());
        let c = compute_normals(&l.mesh, NormalWeighting::Angle, 30.0);
        assert!(c.validate().is_ok());
        // Every normal, the file's and the computed ones, is unit length or zero (unlit).
        for n in l.mesh.normals.iter().chain(c.normals.iter()).flatten() {
            let len = n.length();
            assert!(n.is_finite() && (len == 0.0 || (len - 1.0).abs() < 1e-9), "{n:?}");
        }
    }
});
