//! Triangulation of the polygons OBJ and PLY faces may be: a fan from the first corner where
//! that is correct (convex polygons, so their triangles stay what they always were), ear
//! clipping in the polygon's best-fit plane otherwise, as assimp's `TriangulateProcess` does.
//!
//! The best-fit plane is the one of the Newell normal, so slightly non-planar polygons are
//! triangulated as their projection onto it. Every emitted triangle keeps the polygon's
//! winding. Degenerate or self-intersecting polygons never panic or loop: where no ear can be
//! found, the rest of the polygon is fanned, and the work of a whole file is bounded by
//! [`WORK_BUDGET`], after which concave polygons are fanned too (each case counted, so the
//! loader can warn).

use glam::{DVec2, DVec3};

/// Steps (ear candidates visited plus point-in-triangle tests) one file may spend on ear
/// clipping: about a tenth of a second, far above what any real model needs, so that a hostile
/// file with a million-corner polygon is still read in bounded time.
pub const WORK_BUDGET: u64 = 1 << 22;

/// Triangulates polygons for one file and counts the ones that could not be clipped properly.
#[derive(Debug)]
pub(crate) struct Triangulator {
    budget: u64,
    /// Concave polygons fanned because the file's work budget ran out.
    pub over_budget: u64,
    /// Polygons where no ear was left (self-intersecting or degenerate): the rest was fanned.
    pub not_simple: u64,
    /// Concave polygons that were ear-clipped.
    pub clipped: u64,
    pts: Vec<DVec2>,
    next: Vec<usize>,
    prev: Vec<usize>,
}

impl Default for Triangulator {
    fn default() -> Self {
        Triangulator {
            budget: WORK_BUDGET,
            over_budget: 0,
            not_simple: 0,
            clipped: 0,
            pts: Vec::new(),
            next: Vec::new(),
            prev: Vec::new(),
        }
    }
}

fn cross2(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Fans corners `from[k]` (a polygon's remaining corners, in order) into `out`.
fn fan(from: &[usize], out: &mut Vec<[usize; 3]>) {
    for k in 1..from.len().saturating_sub(1) {
        out.push([from[0], from[k], from[k + 1]]);
    }
}

impl Triangulator {
    /// One line saying which polygons were not ear-clipped properly, if any were.
    pub fn warning(&self) -> Option<String> {
        let mut parts = Vec::new();
        if self.not_simple > 0 {
            parts.push(format!(
                "{} polygons are self-intersecting or degenerate and were partly fan-triangulated",
                self.not_simple
            ));
        }
        if self.over_budget > 0 {
            parts.push(format!(
                "{} concave polygons were fan-triangulated because the file's triangulation work limit was reached",
                self.over_budget
            ));
        }
        (!parts.is_empty()).then(|| parts.join("; "))
    }

    /// Triangulates the polygon whose corners are at `p` (in order), appending triangles of
    /// corner numbers (indices into `p`) to `out`.
    pub fn triangulate(&mut self, p: &[DVec3], out: &mut Vec<[usize; 3]>) {
        let n = p.len();
        let all: Vec<usize> = (0..n).collect();
        if n <= 3 {
            fan(&all, out);
            return;
        }
        // Newell's normal, about the first corner so that large offsets do not cancel.
        let mut nrm = DVec3::ZERO;
        for i in 0..n {
            let a = p[i] - p[0];
            let b = p[(i + 1) % n] - p[0];
            nrm += DVec3::new(
                (a.y - b.y) * (a.z + b.z),
                (a.z - b.z) * (a.x + b.x),
                (a.x - b.x) * (a.y + b.y),
            );
        }
        let len = nrm.length();
        if !(len.is_finite() && len > 0.0) {
            // No plane (all corners on a line or a point, or overflow): nothing to clip in.
            fan(&all, out);
            return;
        }
        let w = nrm / len;
        // An orthonormal (u, v) with u × v = w, so the polygon's winding is counter-clockwise.
        let helper = if w.x.abs() < 0.5 { DVec3::X } else { DVec3::Y };
        let u = helper.cross(w).normalize();
        let v = w.cross(u);
        self.pts.clear();
        self.pts.extend(
            p.iter()
                .map(|q| DVec2::new((*q - p[0]).dot(u), (*q - p[0]).dot(v))),
        );
        let pts = &self.pts;

        // Convex (every turn left or straight, and once around): the fan is correct.
        let mut convex = true;
        let mut turning = 0.0;
        for i in 0..n {
            let e1 = pts[i] - pts[(i + n - 1) % n];
            let e2 = pts[(i + 1) % n] - pts[i];
            let c = cross2(e1, e2);
            let scale = e1.length() * e2.length();
            if c < -1e-12 * scale || !c.is_finite() {
                convex = false;
                break;
            }
            turning += libm::atan2(c, e1.dot(e2));
        }
        if convex && turning < 3.0 * std::f64::consts::PI {
            fan(&all, out);
            return;
        }
        if self.budget < n as u64 {
            self.over_budget += 1;
            fan(&all, out);
            return;
        }
        self.clipped += 1;
        self.clip(n, out);
    }

    /// Ear clipping of the projected polygon in `self.pts`.
    fn clip(&mut self, n: usize, out: &mut Vec<[usize; 3]>) {
        self.next.clear();
        self.next.extend((0..n).map(|i| (i + 1) % n));
        self.prev.clear();
        self.prev.extend((0..n).map(|i| (i + n - 1) % n));
        let (pts, next, prev) = (&self.pts, &mut self.next, &mut self.prev);
        let turn = |a: usize, b: usize, c: usize| cross2(pts[b] - pts[a], pts[c] - pts[b]);
        let mut left = n;
        let mut i = 0usize;
        // Candidates visited since the last clip: a full round without an ear means none is left.
        let mut since = 0usize;
        // Also allow dropping a straight corner (zero turn) once no proper ear is left.
        let mut allow_straight = false;
        while left > 3 {
            if self.budget == 0 {
                self.over_budget += 1;
                break;
            }
            self.budget -= 1;
            let (a, c) = (prev[i], next[i]);
            let t = turn(a, i, c);
            let candidate = t > 0.0 || (allow_straight && t == 0.0);
            let mut ear = candidate;
            if candidate {
                // No other remaining corner may lie inside or on the triangle (a, i, c); only
                // corners that do not turn left can, in a simple polygon.
                let (pa, pi, pc) = (pts[a], pts[i], pts[c]);
                let mut j = next[c];
                while j != a {
                    if self.budget == 0 {
                        break;
                    }
                    self.budget -= 1;
                    let q = pts[j];
                    if q != pa
                        && q != pi
                        && q != pc
                        && turn(prev[j], j, next[j]) <= 0.0
                        && cross2(pi - pa, q - pa) >= 0.0
                        && cross2(pc - pi, q - pi) >= 0.0
                        && cross2(pa - pc, q - pc) >= 0.0
                    {
                        ear = false;
                        break;
                    }
                    j = next[j];
                }
                if self.budget == 0 && j != a {
                    ear = false;
                }
            }
            if ear {
                if t != 0.0 {
                    out.push([a, i, c]);
                }
                next[a] = c;
                prev[c] = a;
                left -= 1;
                since = 0;
                allow_straight = false;
                // Step back: clipping `i` can only have made its neighbours ears.
                i = a;
                continue;
            }
            since += 1;
            if since > left {
                if allow_straight {
                    self.not_simple += 1;
                    break;
                }
                allow_straight = true;
                since = 0;
            }
            i = next[i];
        }
        // The last triangle, or what no ear could be cut from, as a fan.
        let mut rest = Vec::with_capacity(left);
        let mut j = i;
        for _ in 0..left {
            rest.push(j);
            j = next[j];
        }
        fan(&rest, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(p: &[DVec3], tris: &[[usize; 3]]) -> f64 {
        tris.iter()
            .map(|t| (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]).z * 0.5)
            .sum()
    }

    fn poly(xy: &[(f64, f64)]) -> Vec<DVec3> {
        xy.iter().map(|&(x, y)| DVec3::new(x, y, 0.0)).collect()
    }

    #[test]
    fn convex_polygons_keep_the_fan() {
        let p = poly(&[(0., 0.), (2., 0.), (3., 1.), (2., 2.), (0., 2.)]);
        let mut out = Vec::new();
        let mut t = Triangulator::default();
        t.triangulate(&p, &mut out);
        assert_eq!(out, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        assert_eq!(t.clipped, 0);
    }

    #[test]
    fn concave_polygons_are_clipped_with_positive_triangles() {
        // An L listed from a corner that does not see the others, and a comb.
        let l = poly(&[(1., 1.), (2., 1.), (2., 0.), (0., 0.), (0., 2.), (1., 2.)]);
        let l: Vec<DVec3> = l.into_iter().rev().collect();
        let comb = poly(&[
            (0., 0.),
            (5., 0.),
            (5., 3.),
            (4., 3.),
            (4., 1.),
            (3., 1.),
            (3., 3.),
            (2., 3.),
            (2., 1.),
            (1., 1.),
            (1., 3.),
            (0., 3.),
        ]);
        for (p, want) in [(l, 3.0), (comb, 5.0 + 3.0 * 2.0)] {
            let mut out = Vec::new();
            let mut t = Triangulator::default();
            t.triangulate(&p, &mut out);
            assert_eq!(out.len(), p.len() - 2);
            assert!((area(&p, &out) - want).abs() < 1e-12, "{out:?}");
            for tri in &out {
                assert!(area(&p, &[*tri]) > 0.0, "{tri:?} is back-facing");
            }
            assert_eq!((t.clipped, t.not_simple), (1, 0));
        }
    }

    #[test]
    fn random_star_shaped_polygons_are_tiled_exactly() {
        // Star-shaped polygons (random radii at increasing angles) are simple, so ear clipping
        // must succeed: n − 2 triangles, none back-facing, areas summing to the polygon's.
        let mut g = crate::util::SplitMix64(0x1234_5678);
        let mut rnd = || g.unit();
        let mut concave = 0;
        for round in 0..500 {
            let n = 4 + round % 40;
            let p: Vec<DVec3> = (0..n)
                .map(|i| {
                    let a = (i as f64 + 0.8 * rnd()) * std::f64::consts::TAU / n as f64;
                    let r = 0.2 + rnd();
                    DVec3::new(r * libm::cos(a), r * libm::sin(a), 0.01 * rnd())
                })
                .collect();
            let shoelace: f64 = (0..n)
                .map(|i| {
                    let (a, b) = (p[i], p[(i + 1) % n]);
                    0.5 * (a.x * b.y - b.x * a.y)
                })
                .sum();
            let mut t = Triangulator::default();
            let mut out = Vec::new();
            t.triangulate(&p, &mut out);
            concave += t.clipped;
            assert_eq!(out.len(), n - 2, "round {round}");
            assert_eq!((t.not_simple, t.over_budget), (0, 0), "round {round}");
            for tri in &out {
                assert!(area(&p, &[*tri]) > 0.0, "round {round}: {tri:?}");
            }
            let sum = area(&p, &out);
            assert!(
                (sum - shoelace).abs() < 1e-9,
                "round {round}: {sum} vs {shoelace}"
            );
        }
        assert!(concave > 400, "only {concave} concave polygons");
    }

    #[test]
    fn hostile_polygons_terminate() {
        // A bow tie, a figure that doubles back on itself, and collinear corners.
        for p in [
            poly(&[(0., 0.), (1., 1.), (1., 0.), (0., 1.)]),
            poly(&[(0., 0.), (2., 0.), (1., 0.), (3., 0.), (0., 1.), (1., -1.)]),
            poly(&[(0., 0.), (1., 0.), (2., 0.), (3., 0.)]),
            poly(&[
                (0., 0.),
                (1e300, 0.),
                (-1e300, 1e300),
                (0., -1e300),
                (5., 5.),
            ]),
        ] {
            let mut out = Vec::new();
            Triangulator::default().triangulate(&p, &mut out);
            assert!(out.len() <= p.len() - 2);
            assert!(out.iter().flatten().all(|&k| k < p.len()));
        }
        // A large zig-zag with a tiny budget is finished by a fan.
        let zig: Vec<(f64, f64)> = (0..2000)
            .map(|i| (i as f64, if i % 2 == 0 { 0.0 } else { 1.0 }))
            .chain([(2000.0, -5.0), (0.0, -5.0)])
            .collect();
        let p = poly(&zig);
        let mut t = Triangulator {
            budget: 5000,
            ..Triangulator::default()
        };
        let mut out = Vec::new();
        t.triangulate(&p, &mut out);
        assert_eq!(t.over_budget, 1);
        assert!(t.warning().is_some());
    }
}
