//! The memo tables the lanes share, and the span memo's key and entry.

use super::*;

/// The memo tables of the fast kernels, shared by every lane of a device: each entry is a pure
/// function of its key (a squared length, a pow input, an ends' cosine, a triangle) under the
/// device's functional section and the frame, so which lane filled it cannot change a value or
/// a count, and one set of tables is a quarter of four lanes' footprint with the hits of all.
#[derive(Debug, Clone)]
pub struct Memos {
    /// rsqrt and specular by input (present with the pixel kernel).
    pub(super) phong: Option<PhongMemo>,
    /// z-recurrence chains by cosine.
    pub(super) z: Option<ZMemo>,
    /// [`Math::tri_in_range`] by sequence number (`seq mod TRI_MEMO`): `(seq, proven)`, or
    /// `u64::MAX` for an empty entry. The scoreboard holds at most 64 triangles in flight,
    /// so those never evict each other.
    pub(super) tri: [(u64, bool); TRI_MEMO],
    /// The sequencer's parent row spans by `(seq, y)` (direct-mapped, [`SPAN_MEMO`] entries;
    /// present with the default device's normalisation kernel, [`Math::span_memo_applies`]).
    pub(super) span: Option<Box<[SpanMemo]>>,
}

/// Entries of [`Memos::tri`] (the scoreboard's largest capacity).
pub(super) const TRI_MEMO: usize = 64;

/// Entries of [`Memos::span`]: lanes sharing a parent row plan it up to a few hundred spans
/// apart (256 entries keep 3,485 of the default scene's 3,513 repeats).
pub(super) const SPAN_MEMO: usize = 256;

/// What a plan adds to a lane's pending counts (the dot product, the square roots with their
/// argument conversions, the reciprocals), kept so that a span memo hit replays them.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PlanCounts {
    pub(super) dot_ops: u32,
    pub(super) dot_ie: u32,
    pub(super) conv_ie: u32,
    pub(super) sq_ops: u32,
    pub(super) sq_ie: u32,
    pub(super) rc_ops: u32,
    pub(super) rc_ie: u32,
}

/// One parent row span's exact end normals and plan with every count they added.
#[derive(Debug, Clone, Copy)]
pub(super) struct SpanMemo {
    /// `seq << 32 | y`.
    pub(super) key: u64,
    /// The parent's first and last pixel on the row (`(i32::MAX, i32::MIN)`: empty).
    pub(super) px: (i32, i32),
    pub(super) na: [i64; 3],
    pub(super) nb: [i64; 3],
    pub(super) plan: ZPlan,
    /// The end normalisations' counts.
    pub(super) tally: KernelTally,
    pub(super) pc: PlanCounts,
}

/// The parent row span a sequencer plans: its key in [`Memos::span`].
#[derive(Debug, Clone, Copy)]
pub struct SpanKey {
    /// Parent sequence number.
    pub seq: u32,
    /// Row.
    pub y: u32,
    /// Parent's first pixel on the row.
    pub pxl: i32,
    /// Parent's last pixel on the row.
    pub pxr: i32,
}

impl SpanKey {
    #[inline(always)]
    pub(super) fn index(&self) -> usize {
        (self.seq.wrapping_mul(0x9E37_79B9) ^ self.y) as usize & (SPAN_MEMO - 1)
    }
}

/// The node unit's fast kernel on one node, `(l + r) · w` per component: `ok` is cleared
/// where the fast path declines, `e` counts its inexact roundings (one copy for
/// [`Math::node`] and [`Math::span_nodes`]).
#[inline(always)]
pub(super) fn node_fast(
    op: &FastOp,
    l: [i64; 3],
    r: [i64; 3],
    w: i64,
    ok: &mut bool,
    e: &mut u64,
) -> [i64; 3] {
    // Written out: `[0, 1, 2].map` with this closure is an out-of-line `try_map`.
    [
        op.apply(l[0].wrapping_add(r[0]).wrapping_mul(w), ok, e),
        op.apply(l[1].wrapping_add(r[1]).wrapping_mul(w), ok, e),
        op.apply(l[2].wrapping_add(r[2]).wrapping_mul(w), ok, e),
    ]
}

impl Memos {
    /// Empty tables for the lanes of `m`'s datapath on frame `fr`.
    pub fn new(m: &Math, fr: &Frame) -> Memos {
        Memos {
            phong: m.kernel.as_ref().map(|k| k.memo_dev(&m.dp)),
            z: ZMemo::new(&m.dp, fr),
            tri: [(u64::MAX, false); TRI_MEMO],
            span: m.span_memo_applies().then(|| {
                let empty = SpanMemo {
                    key: 0,
                    px: (i32::MAX, i32::MIN),
                    na: [0; 3],
                    nb: [0; 3],
                    plan: ZPlan::default(),
                    tally: KernelTally::default(),
                    pc: PlanCounts::default(),
                };
                vec![empty; SPAN_MEMO].into_boxed_slice()
            }),
        }
    }
}
