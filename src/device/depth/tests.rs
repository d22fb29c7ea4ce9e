//! The writer record's widening and the order test's separation.

use super::scoreboard::{outside, sep_edges};
use super::WriterCycles;

#[test]
fn writer_cycles_widen_keeping_their_values() {
    let mut w = WriterCycles::Narrow(vec![0, 7, u32::MAX]);
    assert_eq!(w.to_vec(), [0, 7, u32::MAX as u64]);
    w.widen();
    assert_eq!(w, WriterCycles::Wide(vec![0, 7, u32::MAX as u64]));
    w.widen();
    assert_eq!((w.len(), w.get(2)), (3, u32::MAX as u64));
}

fn separated(a: &[(i64, i64); 3], b: &[(i64, i64); 3]) -> bool {
    outside(&sep_edges(a), b)
}

#[test]
fn shared_edge_separates_and_overlap_does_not() {
    // Counter-clockwise in the `e ≥ 0` sense (area2 > 0), sharing the edge (16,0)-(0,16).
    let a = [(0, 0), (16, 0), (0, 16)];
    let b = [(16, 0), (16, 16), (0, 16)];
    assert!(separated(&a, &b) | separated(&b, &a));
    // `c` overlaps `a`'s interior: no edge of either separates them.
    let c = [(4, 4), (32, 4), (4, 32)];
    assert!(!separated(&a, &c) && !separated(&c, &a));
    // `d` touches `a` at (8,8) from the outer side of `a`'s edge (16,0)->(0,16), which is
    // not top-left (it excludes e = 0): separated.
    let d = [(8, 8), (24, 8), (8, 24)];
    assert!(separated(&a, &d));
    // `f` touches `a` at (0,8) from the outer side of the top-left edge (0,16)->(0,0),
    // which covers e = 0: that edge alone does not separate them (nor does any other).
    let f = [(0, 8), (-16, 16), (-16, 0)];
    assert!(!separated(&a, &f) && !separated(&f, &a));
}
