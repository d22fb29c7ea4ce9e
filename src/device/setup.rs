//! The front end: the host feeding the triangle FIFO, the vertex-lighting unit and the setup &
//! classify unit (both shared by all lanes).
//!
//! - `vertex_light`: lights the vertices a triangle's method needs (three for Gouraud and
//!   adaptive, the face normal for flat, none for Phong), one per interval; the result after
//!   (ops − 1)·interval + latency. Ports `tri_in` (triangle FIFO), `tri_out`.
//! - `setup`: the plane setup and the M2 classifier ([`crate::shade::setup::setup`]), one
//!   triangle per interval, result after the latency. Ports `tri_in`, `setup_out` (to dispatch).

use super::fifo::{Fifo, Pipe};
use super::nap::FrontNaps;
use super::{Clock, Ctx, LoopMode, Tap, ST_BUSY, ST_IDLE, ST_OUT_FULL};
use crate::fixed::OverflowError;
use crate::scene::screen::ScreenTri;
use crate::shade::datapath::{Datapath, FastCounts, PixelKernel};
use crate::shade::plane::{Plane, TriGeom};
use crate::shade::setup::{setup, setup_memo, SetupCounters, TriSetup, VertexMemo};
use crate::shade::{Class, Method};

/// A set-up triangle as a pipeline token.
#[derive(Debug, Clone, Copy)]
pub struct SetupTok(pub TriSetup);

impl Default for SetupTok {
    fn default() -> Self {
        SetupTok(blank_setup())
    }
}

/// An empty set-up record (unused slots).
pub fn blank_setup() -> TriSetup {
    let geom = TriGeom {
        v: [(0, 0); 3],
        sub_bits: 1,
        area2: 0,
        anchor: (0, 0),
    };
    TriSetup {
        geom,
        class: Class::Flat,
        decision: None,
        depth: Plane::default(),
        color: [Plane::default(); 3],
        normal: [Plane::default(); 3],
        flat: [0; 3],
    }
}

/// Records the triangle entering setup: snapped vertices, quantised depths and normals.
fn tap_in(cx: &mut Ctx, i: u32, t: &ScreenTri) {
    use crate::shade::frame::{quantize, quantize3};
    let f = &cx.fr.func;
    let (fmt, r) = (f.formats, f.rounding.input);
    let mut v = [0i128; 22];
    v[0] = i as i128;
    for (k, vx) in t.v.iter().enumerate() {
        let n = quantize3(vx.normal, fmt.normal, r);
        let w = [vx.x, vx.y, quantize(vx.z, fmt.depth, r), n[0], n[1], n[2]];
        for (j, x) in w.iter().enumerate() {
            v[1 + 6 * k + j] = *x as i128;
        }
    }
    let fnm = quantize3(t.face_normal, fmt.normal, r);
    for j in 0..3 {
        v[19 + j] = fnm[j] as i128;
    }
    cx.tap(Tap::SetupIn, 0, &v);
}

/// The class as a 2-bit code: flat 0, Gouraud 1, Phong 2.
pub fn class_code(c: Class) -> i128 {
    match c {
        Class::Flat => 0,
        Class::Gouraud => 1,
        Class::Phong => 2,
    }
}

/// The vertex-lighting unit.
#[derive(Debug, Clone)]
pub struct VertexLight {
    /// Clock index.
    pub clock: usize,
    /// Statistics slot.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Triangles (input indices) to setup.
    pub pipe: Pipe<u32>,
    /// Vertex lighting operations.
    pub ops: u64,
}

impl VertexLight {
    /// A unit with its pipeline.
    pub fn new(clock: usize, stat: usize, lat: u32, ii: u32) -> VertexLight {
        VertexLight {
            clock,
            stat,
            st: 0,
            pipe: Pipe::new(Pipe::<u32>::regs(lat, ii)),
            ops: 0,
        }
    }

    /// One cycle of the unit napping in `front.vlight` (the loop's nap rule,
    /// docs/device.md "Naps"): unless its nap holds, take a triangle from `input` when the
    /// unit's clock is free and its pipe has room. A take clears its own nap and setup's
    /// (`front.setup`, which reads this pipe); a tick without one naps until its clock's next issue,
    /// or until a neighbour wakes it (the host's push, setup's take). `FF` is the loop's
    /// fast-forward.
    #[inline(always)]
    pub fn tick<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Fifo<u32>,
        front: &mut FrontNaps,
    ) {
        if cx.napping::<M>(front.vlight) {
            return;
        }
        let now = cx.now;
        let clk = &mut clocks[self.clock];
        if !clk.free(now) {
            cx.put(&mut self.st, self.stat, ST_BUSY);
            cx.rest::<M>(&mut front.vlight, clk.next_issue);
            return;
        }
        if input.is_empty() {
            cx.put(&mut self.st, self.stat, ST_IDLE);
            cx.rest::<M>(&mut front.vlight, u64::MAX);
            return;
        }
        if self.pipe.is_full() {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            cx.rest::<M>(&mut front.vlight, u64::MAX);
            return;
        }
        let t = input.pop(cx.now);
        let ops: u32 = match cx.cfg.method {
            Method::Gouraud | Method::Adaptive => 3,
            Method::Flat => 1,
            Method::Phong => 0,
        };
        cx.fire(self.stat);
        // (The host, upstream, ticks after every unit and never naps.)
        front.vlight = 0;
        front.setup = 0;
        if ops == 0 {
            self.pipe.push(now, t);
            cx.put(&mut self.st, self.stat, ST_IDLE);
            return;
        }
        self.ops += ops as u64;
        let ready = clk.issue_n(now, self.stat as u16, ops);
        self.pipe.push(ready, t);
        cx.put(&mut self.st, self.stat, ST_BUSY);
    }
}

/// The setup & classify unit.
#[derive(Debug, Clone)]
pub struct Setup {
    /// Clock index.
    pub clock: usize,
    /// Statistics slot.
    pub stat: usize,
    /// The state last set (a copy of the statistics' record: a repeat costs one compare).
    st: u8,
    /// Set-up triangles to dispatch.
    pub pipe: Pipe<SetupTok>,
    /// Its datapath (vertex lighting and classifier dot products, plane divisions).
    pub dp: Datapath,
    /// Division counters.
    pub sc: SetupCounters,
    /// Triangles per class: flat, Gouraud, Phong.
    pub classes: [u64; 3],
    /// The frame's fused vertex-lighting kernel, built at the first triangle (the frame is
    /// fixed for the device's life): `None` until then, `Some(None)` where it does not apply.
    kernel: Option<Option<PixelKernel>>,
    /// Vertices shared between triangles, for the kernel (see [`setup_memo`]).
    memo: VertexMemo,
}

impl Setup {
    /// A unit with its pipeline and datapath.
    pub fn new(clock: usize, stat: usize, lat: u32, ii: u32, dp: Datapath) -> Setup {
        Setup {
            clock,
            stat,
            st: 0,
            pipe: Pipe::new(Pipe::<SetupTok>::regs(lat, ii)),
            dp,
            sc: SetupCounters::default(),
            classes: [0; 3],
            kernel: None,
            memo: VertexMemo::deferred(),
        }
    }

    /// Adds the vertex memo's deferred counts to the datapath: call before reading its
    /// counters (the end of a run).
    pub fn flush(&mut self) {
        self.memo.flush(&mut self.dp);
    }

    /// One cycle of the unit napping in `front.setup` (the loop's nap rule,
    /// docs/device.md "Naps"): unless its nap holds, set up the triangle at the head of
    /// `input` when it is ready, the unit's clock is free and its pipe has room. A take clears
    /// its own nap, vertex lighting's (`front.vlight`: its pipe has room again) and dispatch's (`front.dispatch`:
    /// this pipe changed); a tick without one naps until its earliest timer (its clock's next
    /// issue, the head's leaving cycle), or until a neighbour wakes it. `FF` is the loop's
    /// fast-forward.
    #[inline(always)]
    pub fn tick<M: LoopMode>(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<u32>,
        tris: &[ScreenTri],
        sub_bits: u32,
        front: &mut FrontNaps,
    ) -> Result<(), OverflowError> {
        if cx.napping::<M>(front.setup) {
            return Ok(());
        }
        let now = cx.now;
        let clk = &mut clocks[self.clock];
        if !clk.free(now) {
            cx.put(&mut self.st, self.stat, ST_BUSY);
            cx.rest::<M>(&mut front.setup, clk.next_issue);
            return Ok(());
        }
        let Some(&i) = input.ready(now) else {
            let w = input.pending(now).unwrap_or(u64::MAX);
            cx.put(&mut self.st, self.stat, ST_IDLE);
            cx.rest::<M>(&mut front.setup, w);
            return Ok(());
        };
        if self.pipe.is_full() {
            cx.put(&mut self.st, self.stat, ST_OUT_FULL);
            cx.rest::<M>(&mut front.setup, u64::MAX);
            return Ok(());
        }
        self.start(cx, clocks, input, i, tris, sub_bits)?;
        front.dispatch = 0;
        front.setup = 0;
        front.vlight = 0;
        Ok(())
    }

    /// Takes triangle `i` from the input and sets it up: out of line, so the waiting cycles
    /// (all but one in `interval`) run only the checks above.
    #[inline(never)]
    fn start(
        &mut self,
        cx: &mut Ctx,
        clocks: &mut [Clock],
        input: &mut Pipe<u32>,
        i: u32,
        tris: &[ScreenTri],
        sub_bits: u32,
    ) -> Result<(), OverflowError> {
        let now = cx.now;
        input.pop();
        if cx.want_transfers {
            tap_in(cx, i, &tris[i as usize]);
        }
        let kernel = self
            .kernel
            .get_or_insert_with(|| self.dp.pixel_kernel(cx.fr));
        let t = &tris[i as usize];
        let s = match kernel {
            Some(k) => {
                // The kernel's counts go to the units at once, so the counters read as if
                // the checked vertex lighting had run.
                let mut fc = FastCounts::default();
                let s = setup_memo(
                    &mut self.dp,
                    cx.fr,
                    t,
                    sub_bits,
                    &cx.cfg,
                    &mut self.sc,
                    k,
                    &mut fc,
                    &mut self.memo,
                );
                self.dp.add_fast_counts(&fc);
                s?
            }
            None => setup(&mut self.dp, cx.fr, t, sub_bits, &cx.cfg, &mut self.sc)?,
        };
        self.classes[match s.class {
            Class::Flat => 0,
            Class::Gouraud => 1,
            Class::Phong => 2,
        }] += 1;
        let ready = clocks[self.clock].issue(now, self.stat as u16);
        self.pipe.push(ready, SetupTok(s));
        cx.fire(self.stat);
        cx.put(&mut self.st, self.stat, ST_BUSY);
        Ok(())
    }
}
