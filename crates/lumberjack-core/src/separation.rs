//! Step 2 of the method (paper, Section 2, "Step 2 - constraints graph generation"): are two
//! trajectories of different aircraft separated at every instant?
//!
//! Separation is 3-D: a pair is in conflict only while it is closer than the horizontal
//! minimum *and* than the vertical minimum at the same instant. On a pair of overlapping legs
//! the altitude difference is linear in time, so the instants when the pair is vertically
//! too close form one interval, found exactly; the horizontal test runs on that interval only.
//!
//! Two entry points:
//! - [`min_distance_nm`]: the exact minimum horizontal distance over continuous time while
//!   vertically too close. Each pair of overlapping legs gives a relative position that is
//!   quadratic in time (speeds change linearly, headings and winds are constant on a leg), so
//!   the squared distance is a quartic; its minimum is at an interval end or at a root of its
//!   cubic derivative, which is bracketed between the derivative's own turning points and
//!   found by bisection. No close approach between sample points can be missed, because there
//!   are no sample points.
//! - [`Separation::compatible`]: the predicate the search calls lazily. It first compares, for
//!   each of [`CHUNKS`] time windows, the bounding boxes of the two trajectories; only windows
//!   whose boxes come closer than the minimum run the exact test, with early exit.
//!
//! A pair is checked from time 0 until the later of the two exits: an aircraft that has left
//! goes on straight along its last leg, so it cannot vanish from under the other one.
//! This module reads trajectories and nothing else.

use crate::geometry::{PointNm, VectorNm};
use crate::model::{Conflict, SeparationMinima};
use crate::trajectory::{Leg, TrajectoryRef, TrajectorySet};

/// Number of time windows of the prefilter.
pub const CHUNKS: usize = 16;

/// Relative motion of two legs over `[0, len]` seconds from a common start:
/// `d(t) = d0 + d1 t + d2 t^2`, with `d0` in NM, `d1` in NM/s and `d2` in NM/s^2.
#[derive(Debug, Clone, Copy)]
struct Relative {
    d0: VectorNm,
    d1: VectorNm,
    d2: VectorNm,
    len: f64,
    /// The two legs' buffers (`Leg::buffer_nm`): the room kept on top of the minimum.
    extra_nm: f64,
}

#[inline]
fn relative(a: &Leg, b: &Leg, t0: f64, t1: f64) -> Relative {
    let (pa, va, qa) = leg_poly(a, t0);
    let (pb, vb, qb) = leg_poly(b, t0);
    Relative {
        d0: pa - pb,
        d1: va - vb,
        d2: qa - qb,
        len: t1 - t0,
        extra_nm: a.buffer_nm + b.buffer_nm,
    }
}

/// Ground position at `t0`, ground velocity in NM/s at `t0`, and half the acceleration in
/// NM/s^2 (along the heading: the wind is constant on a leg).
#[inline]
fn leg_poly(l: &Leg, t0: f64) -> (PointNm, VectorNm, VectorNm) {
    let dt = t0 - l.t0_s;
    let u = l.dir.into_inner();
    let s = (l.v0_kt * dt + 0.5 * l.a_kt_per_s * dt * dt) / 3600.0;
    (
        l.start + u * s + l.wind_kt * (dt / 3600.0),
        (u * (l.v0_kt + l.a_kt_per_s * dt) + l.wind_kt) / 3600.0,
        u * (l.a_kt_per_s / 7200.0),
    )
}

/// The altitudes a leg may be at, at `t0`: the lowest, the highest, and their common rate
/// (ft/s). The plan's altitude when the leg holds no band; the band, constant, when it does.
#[inline]
fn extent_at(l: &Leg, t0: f64) -> (f64, f64, f64) {
    match l.band.range_ft() {
        None => {
            let z = l.altitude_at(t0);
            (z, z, l.rate_fpm / 60.0)
        }
        Some((lo, hi)) => (lo, hi, 0.0),
    }
}

/// The part of `[t0, t1]` during which two legs are closer than `vert_ft` vertically (the
/// whole of it when the minimum is zero: it then separates nobody); `None` when they never
/// are. Each leg is at one altitude, or anywhere in its band ([`extent_at`]); the pair is
/// close when `lo_a - hi_b < vert` and `lo_b - hi_a < vert`. Both sides are linear in time
/// with opposite slopes, and their sum is at most 0 (the bands' widths), so this is one
/// interval. Without bands it is `|z_a - z_b| < vert`, computed as before.
#[inline]
fn vertically_close(a: &Leg, b: &Leg, t0: f64, t1: f64, vert_ft: f64) -> Option<(f64, f64)> {
    if vert_ft <= 0.0 {
        return Some((t0, t1));
    }
    let (lo_a, hi_a, ka) = extent_at(a, t0);
    let (lo_b, hi_b, kb) = extent_at(b, t0);
    let (above, below) = (lo_a - hi_b, lo_b - hi_a);
    let k = ka - kb;
    if k == 0.0 {
        return (above < vert_ft && below < vert_ft).then_some((t0, t1));
    }
    let (ta, tb) = (t0 + (vert_ft - above) / k, t0 + (below - vert_ft) / k);
    let (lo, hi) = (ta.min(tb).max(t0), ta.max(tb).min(t1));
    (lo < hi).then_some((lo, hi))
}

impl Relative {
    /// The same motion over `[s, e]` (relative times), restarted at `s`.
    fn window(&self, s: f64, e: f64) -> Relative {
        Relative {
            d0: self.d0 + (self.d1 + self.d2 * s) * s,
            d1: self.d1 + self.d2 * (2.0 * s),
            d2: self.d2,
            len: e - s,
            extra_nm: self.extra_nm,
        }
    }

    #[inline]
    fn dist2(&self, t: f64) -> f64 {
        let d = self.d0 + (self.d1 + self.d2 * t) * t;
        d.dot(&d)
    }

    /// Minimum squared distance over `[0, len]`.
    #[inline]
    fn min_dist2(&self) -> f64 {
        let (d0, d1, d2) = (&self.d0, &self.d1, &self.d2);
        let mut best = self.dist2(0.0).min(self.dist2(self.len));
        let c3 = 2.0 * d2.dot(d2);
        if c3 == 0.0 {
            let vv = d1.dot(d1);
            if vv > 0.0 {
                let t = (-d0.dot(d1) / vv).clamp(0.0, self.len);
                best = best.min(self.dist2(t));
            }
            return best;
        }
        // f'(t)/2 = c3 t^3 + c2 t^2 + c1 t + c0; its turning points split [0, len] into
        // intervals on which it is monotone, each holding at most one root.
        let c2 = 3.0 * d1.dot(d2);
        let c1 = d1.dot(d1) + 2.0 * d0.dot(d2);
        let c0 = d0.dot(d1);
        let g = |t: f64| ((c3 * t + c2) * t + c1) * t + c0;
        let mut cuts = [0.0, self.len, self.len, self.len];
        let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            let q = -0.5 * (qb + qb.signum() * sq);
            let (mut r1, mut r2) = (q / qa, if q != 0.0 { qc / q } else { 0.0 });
            if r1 > r2 {
                std::mem::swap(&mut r1, &mut r2);
            }
            cuts[1] = r1.clamp(0.0, self.len);
            cuts[2] = r2.clamp(0.0, self.len);
        }
        for w in 0..3 {
            let (mut lo, mut hi) = (cuts[w], cuts[w + 1]);
            if hi <= lo {
                continue;
            }
            let (glo, ghi) = (g(lo), g(hi));
            if glo == 0.0 {
                best = best.min(self.dist2(lo));
                continue;
            }
            if glo.signum() == ghi.signum() {
                continue;
            }
            // Safeguarded Newton: quadratic convergence, bisection when a step leaves the
            // bracket.
            let dg = |t: f64| (3.0 * c3 * t + 2.0 * c2) * t + c1;
            let mut t = 0.5 * (lo + hi);
            for _ in 0..100 {
                let gt = g(t);
                if gt == 0.0 {
                    break;
                }
                if gt.signum() == glo.signum() {
                    lo = t;
                } else {
                    hi = t;
                }
                let d = dg(t);
                let newton = if d != 0.0 { t - gt / d } else { f64::NAN };
                let next = if newton > lo && newton < hi {
                    newton
                } else {
                    0.5 * (lo + hi)
                };
                if (next - t).abs() < 1e-10 || hi - lo < 1e-10 {
                    t = next;
                    break;
                }
                t = next;
            }
            best = best.min(self.dist2(t.clamp(cuts[w], cuts[w + 1])));
        }
        best
    }
}

impl Relative {
    /// True when the distance stays at least `sep_nm` plus both buffers over `[0, len]`: the
    /// exact answer, reached through cheap bounds first.
    #[inline]
    fn separated(&self, sep_nm: f64) -> bool {
        let sep2 = (sep_nm + self.extra_nm).powi(2);
        if self.dist2(0.0) < sep2 || self.dist2(self.len) < sep2 {
            return false;
        }
        let (d0, d1, d2) = (&self.d0, &self.d1, &self.d2);
        let vv = d1.dot(d1);
        let lin_min2 = if vv > 0.0 {
            let t = (-d0.dot(d1) / vv).clamp(0.0, self.len);
            let d = d0 + d1 * t;
            d.dot(&d)
        } else {
            d0.dot(d0)
        };
        // `dot` rather than `norm`: nalgebra's `norm_squared` starts from a zero it adds.
        let curve = d2.dot(d2).sqrt() * self.len * self.len;
        if curve == 0.0 {
            return lin_min2 >= sep2;
        }
        // |d(t)| >= |d0 + d1 t| - |d2| len^2 over the interval.
        let lower = lin_min2.sqrt() - curve;
        if lower > 0.0 && lower * lower >= sep2 {
            return true;
        }
        self.min_dist2() >= sep2
    }
}

/// Walks the overlapping legs of two trajectories over `[t_from, t_to]`, calling `f` with
/// each relative motion while they are closer than `vert_ft` vertically; stops early when
/// `f` returns false.
#[inline]
fn for_each_overlap(
    a: &[Leg],
    b: &[Leg],
    t_from: f64,
    t_to: f64,
    vert_ft: f64,
    mut f: impl FnMut(&Relative) -> bool,
) -> bool {
    // Trajectories have a handful of legs: a forward scan beats a binary search.
    let start = |legs: &[Leg]| {
        let mut k = 0;
        while k + 1 < legs.len() && legs[k + 1].t0_s <= t_from {
            k += 1;
        }
        k
    };
    let (mut i, mut j) = (start(a), start(b));
    let mut t = t_from;
    while t < t_to {
        let end_a = a.get(i + 1).map_or(f64::INFINITY, |l| l.t0_s);
        let end_b = b.get(j + 1).map_or(f64::INFINITY, |l| l.t0_s);
        let end = end_a.min(end_b).min(t_to);
        if end > t {
            if let Some((lo, hi)) = vertically_close(&a[i], &b[j], t, end, vert_ft) {
                if !f(&relative(&a[i], &b[j], lo, hi)) {
                    return false;
                }
            }
        }
        t = end;
        if end_a <= end {
            i += 1;
        }
        if end_b <= end {
            j += 1;
        }
    }
    true
}

/// The exact minimum horizontal distance between two trajectories while they are closer than
/// `vert_ft` vertically, from time 0 until the later of their exits (`INFINITY` when they
/// never are).
pub fn min_distance_nm(a: TrajectoryRef<'_>, b: TrajectoryRef<'_>, vert_ft: f64) -> f64 {
    let mut best = f64::INFINITY;
    for_each_overlap(
        a.legs,
        b.legs,
        0.0,
        a.t_exit_s.max(b.t_exit_s),
        vert_ft,
        |r| {
            best = best.min(r.min_dist2());
            true
        },
    );
    best.sqrt()
}

/// The smallest separation guaranteed as flown: the horizontal distance less both buffers,
/// while vertically closer than `vert_ft` (`INFINITY` when never).
pub fn min_flown_distance_nm(a: TrajectoryRef<'_>, b: TrajectoryRef<'_>, vert_ft: f64) -> f64 {
    let mut best = f64::INFINITY;
    let t_to = a.t_exit_s.max(b.t_exit_s);
    for_each_overlap(a.legs, b.legs, 0.0, t_to, vert_ft, |r| {
        best = best.min(r.min_dist2().sqrt() - r.extra_nm);
        true
    });
    best
}

/// True when the two trajectories keep at least one of the two minima (the horizontal one
/// with both buffers on top) at every instant.
pub fn separated(a: TrajectoryRef<'_>, b: TrajectoryRef<'_>, minima: SeparationMinima) -> bool {
    let t_to = a.t_exit_s.max(b.t_exit_s);
    for_each_overlap(a.legs, b.legs, 0.0, t_to, minima.vertical_ft, |r| {
        r.min_dist2() >= (minima.horizontal_nm + r.extra_nm).powi(2)
    })
}

/// A stretch of time during which two trajectories are closer than both minima.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LossWindow {
    pub from_s: f64,
    pub to_s: f64,
    /// The smallest horizontal distance during it.
    pub min_nm: f64,
}

/// The losses of separation between two trajectories, in time order, adjacent stretches
/// merged. Their ends are found by a 1 s scan refined by bisection to a millisecond: this is
/// a report for the controller, the exact tests above decide compatibility.
pub fn losses(
    a: TrajectoryRef<'_>,
    b: TrajectoryRef<'_>,
    minima: SeparationMinima,
) -> Vec<LossWindow> {
    let t_to = a.t_exit_s.max(b.t_exit_s);
    let mut out: Vec<LossWindow> = Vec::new();
    let mut t_piece = 0.0;
    let (mut i, mut j) = (0, 0);
    // Walk the pieces in the same order as `for_each_overlap`, keeping their absolute start.
    while t_piece < t_to {
        let end_a = a.legs.get(i + 1).map_or(f64::INFINITY, |l| l.t0_s);
        let end_b = b.legs.get(j + 1).map_or(f64::INFINITY, |l| l.t0_s);
        let end = end_a.min(end_b).min(t_to);
        if end > t_piece {
            let (la, lb) = (&a.legs[i], &b.legs[j]);
            if let Some((lo, hi)) = vertically_close(la, lb, t_piece, end, minima.vertical_ft) {
                let r = relative(la, lb, lo, hi);
                let sep2 = (minima.horizontal_nm + r.extra_nm).powi(2);
                if r.min_dist2() < sep2 {
                    push_losses(&r, lo, sep2, &mut out);
                }
            }
        }
        t_piece = end;
        if end_a <= end {
            i += 1;
        }
        if end_b <= end {
            j += 1;
        }
    }
    out
}

/// Appends the stretches of `r` (starting at absolute time `t0`) closer than `sqrt(sep2)`,
/// each with its exact minimum.
fn push_losses(r: &Relative, t0: f64, sep2: f64, out: &mut Vec<LossWindow>) {
    let inside = |t: f64| r.dist2(t) < sep2;
    let refine = |mut lo: f64, mut hi: f64| {
        // `inside` differs at lo and hi.
        let at_lo = inside(lo);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if inside(mid) == at_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    };
    let mut close = |s: f64, e: f64| {
        // The smallest distance as flown: a distance, 0 when the buffers may cover all of it.
        let min_nm = (r.window(s, e).min_dist2().sqrt() - r.extra_nm).max(0.0);
        push_merged(out, t0 + s, t0 + e, min_nm);
    };
    let steps = (r.len.ceil() as usize).max(1);
    let at = |k: usize| (k as f64).min(r.len);
    let mut start = inside(0.0).then_some(0.0);
    for k in 1..=steps {
        let (prev, t) = (at(k - 1), at(k));
        match (start, inside(t)) {
            (None, true) => start = Some(refine(prev, t)),
            (Some(s), false) => {
                close(s, refine(prev, t));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        close(s, r.len);
    }
}

fn push_merged(out: &mut Vec<LossWindow>, from_s: f64, to_s: f64, min_nm: f64) {
    match out.last_mut() {
        Some(l) if from_s - l.to_s < 1e-6 => {
            l.to_s = to_s;
            l.min_nm = l.min_nm.min(min_nm);
        }
        _ => out.push(LossWindow {
            from_s,
            to_s,
            min_nm,
        }),
    }
}

/// Bounding boxes of one aircraft's trajectories over the prefilter's time windows.
#[derive(Debug, Clone)]
struct Boxes {
    /// `[min_x, min_y, max_x, max_y]`, window-major: window `k` of trajectory `i` at
    /// `k * len + i`, so that a row (one trajectory against all of another aircraft) reads
    /// each window's boxes in sequence. `f32` rounded outwards: half the memory, still
    /// conservative.
    boxes: Vec<[f32; 4]>,
    /// The same boxes trajectory-major (`i * CHUNKS + k`), for single checks: one
    /// trajectory's windows sit in four cache lines.
    by_trajectory: Vec<[f32; 4]>,
    len: usize,
    /// Per window, the union over all trajectories.
    window_union: Vec<[f64; 4]>,
    /// The whole aircraft: the union over all windows.
    union: [f64; 4],
}

const EMPTY_BOX: [f64; 4] = [
    f64::INFINITY,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NEG_INFINITY,
];

fn down(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) > x {
        f.next_down()
    } else {
        f
    }
}

fn up(x: f64) -> f32 {
    let f = x as f32;
    if f64::from(f) < x {
        f.next_up()
    } else {
        f
    }
}

fn boxes_of(set: &TrajectorySet, chunk_s: f64) -> Boxes {
    let len = set.len();
    let mut boxes = vec![[0f32; 4]; len * CHUNKS];
    let mut window_union = vec![EMPTY_BOX; CHUNKS];
    for i in 0..len {
        let t = set.get(i);
        for k in 0..CHUNKS {
            let (w0, w1) = (k as f64 * chunk_s, (k + 1) as f64 * chunk_s);
            let mut bx = EMPTY_BOX;
            // A coordinate of a leg is monotone but where its velocity (linear in time) changes
            // sign: the extent is the end points and those turning points.
            let mut add = |x: f64, y: f64| {
                bx[0] = bx[0].min(x);
                bx[1] = bx[1].min(y);
                bx[2] = bx[2].max(x);
                bx[3] = bx[3].max(y);
            };
            for (li, l) in t.legs.iter().enumerate() {
                let l_end = t.legs.get(li + 1).map_or(f64::INFINITY, |n| n.t0_s);
                let (s0, s1) = (l.t0_s.max(w0), l_end.min(w1));
                if s1 < s0 {
                    continue;
                }
                // The room the leg keeps around it is part of its extent.
                let b = l.buffer_nm;
                for t in [s0, s1].into_iter().chain(turning_points(*l, s0, s1)) {
                    let p = l.position_at(t);
                    add(p.x - b, p.y - b);
                    add(p.x + b, p.y + b);
                }
            }
            let u = &mut window_union[k];
            for d in 0..2 {
                u[d] = u[d].min(bx[d]);
                u[d + 2] = u[d + 2].max(bx[d + 2]);
            }
            boxes[k * len + i] = [down(bx[0]), down(bx[1]), up(bx[2]), up(bx[3])];
        }
    }
    let mut union = EMPTY_BOX;
    for u in &window_union {
        for d in 0..2 {
            union[d] = union[d].min(u[d]);
            union[d + 2] = union[d + 2].max(u[d + 2]);
        }
    }
    let mut by_trajectory = vec![[0f32; 4]; len * CHUNKS];
    for k in 0..CHUNKS {
        for i in 0..len {
            by_trajectory[i * CHUNKS + k] = boxes[k * len + i];
        }
    }
    Boxes {
        boxes,
        by_trajectory,
        len,
        window_union,
        union,
    }
}

/// The instants in `(s0, s1)` at which a coordinate of the leg's ground velocity is zero.
fn turning_points(l: Leg, s0: f64, s1: f64) -> impl Iterator<Item = f64> {
    let u = l.dir.into_inner();
    let (a, v0, w) = (l.a_kt_per_s, l.v0_kt, l.wind_kt);
    [(u.x, w.x), (u.y, w.y)]
        .into_iter()
        .filter_map(move |(uc, wc)| {
            let rate = a * uc;
            if rate == 0.0 {
                return None;
            }
            let t = l.t0_s - (v0 * uc + wc) / rate;
            (t > s0 && t < s1).then_some(t)
        })
}

#[inline]
fn box_gap2(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let dx = (a[0] - b[2]).max(b[0] - a[2]).max(0.0);
    let dy = (a[1] - b[3]).max(b[1] - a[3]).max(0.0);
    dx * dx + dy * dy
}

#[inline]
fn box_gap2_f32(a: &[f32; 4], b: &[f32; 4]) -> f64 {
    // In f64, so that the subtraction itself cannot round the gap up.
    let f = f64::from;
    let dx = (f(a[0]) - f(b[2])).max(f(b[0]) - f(a[2])).max(0.0);
    let dy = (f(a[1]) - f(b[3])).max(f(b[1]) - f(a[3])).max(0.0);
    dx * dx + dy * dy
}

/// A pair's lower horizontal minimum, until a time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Relaxation {
    sep_nm: f64,
    until_s: f64,
}

/// Compatibility oracle over the trajectory sets of a conflict's aircraft.
#[derive(Debug)]
pub struct Separation<'a> {
    sets: Vec<&'a TrajectorySet>,
    boxes: Vec<Boxes>,
    chunk_s: f64,
    sep_nm: f64,
    sep2: f64,
    /// `relaxed[i * n + j]`: a lower horizontal minimum the pair keeps instead, until a time
    /// (a best effort for pairs that cannot keep the full one); `None` for most pairs.
    relaxed: Vec<Option<Relaxation>>,
    vert_ft: f64,
    /// `live[i * n + j]`: the windows in which some trajectory of `i` may come within the
    /// minimum of some trajectory of `j`. Empty when the two can never conflict (vertically
    /// separated, or always far apart).
    live: Vec<Vec<u8>>,
}

impl<'a> Separation<'a> {
    /// Builds the oracle. `check_sep_nm` is the horizontal distance that compatible pairs must
    /// keep; vertically, the conflict's own minimum.
    pub fn new(conflict: &Conflict, sets: Vec<&'a TrajectorySet>, check_sep_nm: f64) -> Self {
        let minima = SeparationMinima {
            horizontal_nm: check_sep_nm,
            vertical_ft: conflict.separation.vertical_ft,
        };
        Self::with_minima(conflict, sets, minima)
    }

    /// Builds the oracle for pairs that must keep `minima` (one of the two at every instant).
    pub fn with_minima(
        conflict: &Conflict,
        sets: Vec<&'a TrajectorySet>,
        minima: SeparationMinima,
    ) -> Self {
        let check_sep_nm = minima.horizontal_nm;
        let vert_ft = minima.vertical_ft;
        let horizon_s = sets
            .iter()
            .flat_map(|s| s.t_exit_s.iter().copied())
            .fold(1.0, f64::max);
        let chunk_s = horizon_s / CHUNKS as f64 * (1.0 + 1e-12);
        let boxes: Vec<Boxes> = sets.iter().map(|s| boxes_of(s, chunk_s)).collect();
        let n = sets.len();
        // The f32 boxes are rounded outwards by at most a few 1e-6 NM; the exact test decides.
        let sep2 = check_sep_nm * check_sep_nm;
        let mut live = vec![Vec::new(); n * n];
        for i in 0..n {
            for j in 0..n {
                if i == j
                    || bands_apart(conflict, i, j, vert_ft)
                    || box_gap2(&boxes[i].union, &boxes[j].union) >= sep2
                {
                    continue;
                }
                live[i * n + j] = (0..CHUNKS)
                    .filter(|&k| {
                        box_gap2(&boxes[i].window_union[k], &boxes[j].window_union[k]) < sep2
                    })
                    .map(|k| k as u8)
                    .collect();
            }
        }
        Self {
            sets,
            boxes,
            chunk_s,
            sep_nm: check_sep_nm,
            sep2,
            relaxed: vec![None; n * n],
            vert_ft,
            live,
        }
    }

    pub fn separation_nm(&self) -> f64 {
        self.sep_nm
    }

    pub fn vertical_ft(&self) -> f64 {
        self.vert_ft
    }

    /// Lowers the horizontal minimum of `pairs` to `sep_nm` until `until_s`, the full one
    /// applying after it (a best effort for pairs that cannot keep the full one from the
    /// start). The prefilter keeps the full minimum: a larger one only sends more windows to
    /// the exact test.
    pub fn relax(&mut self, pairs: &[(usize, usize)], sep_nm: f64, until_s: f64) {
        let n = self.sets.len();
        let r = Relaxation {
            sep_nm: sep_nm.min(self.sep_nm),
            until_s,
        };
        for &(i, j) in pairs {
            self.relaxed[i * n + j] = Some(r);
            self.relaxed[j * n + i] = Some(r);
        }
    }

    /// The exact test of one window `[w0, w1]` of a pair, with its relaxation if it has one.
    #[inline]
    fn window_separated(&self, pair: usize, a: &[Leg], b: &[Leg], w0: f64, w1: f64) -> bool {
        let v = self.vert_ft;
        let Some(rx) = self.relaxed[pair] else {
            return for_each_overlap(a, b, w0, w1, v, |r| r.separated(self.sep_nm));
        };
        let mid = rx.until_s.clamp(w0, w1);
        (mid <= w0 || for_each_overlap(a, b, w0, mid, v, |r| r.separated(rx.sep_nm)))
            && (mid >= w1 || for_each_overlap(a, b, mid, w1, v, |r| r.separated(self.sep_nm)))
    }

    pub fn aircraft(&self) -> usize {
        self.sets.len()
    }

    pub fn set(&self, i: usize) -> &TrajectorySet {
        self.sets[i]
    }

    /// False when aircraft `i` and `j` can never come within the minimum.
    pub fn interacts(&self, i: usize, j: usize) -> bool {
        !self.live[i * self.sets.len() + j].is_empty()
    }

    /// True when trajectory `a` of aircraft `i` and trajectory `b` of aircraft `j` keep the
    /// minimum at all times.
    #[inline]
    pub fn compatible(&self, i: usize, a: usize, j: usize, b: usize) -> bool {
        let pair = i * self.sets.len() + j;
        let live = &self.live[pair];
        let sep2 = self.sep2;
        if live.is_empty() {
            return true;
        }
        let (si, sj) = (self.sets[i], self.sets[j]);
        let t_to = si.t_exit_s[a].max(sj.t_exit_s[b]);
        let (bi, bj) = (&self.boxes[i], &self.boxes[j]);
        for &k in live {
            let k = k as usize;
            let w0 = k as f64 * self.chunk_s;
            if w0 >= t_to {
                break;
            }
            if box_gap2_f32(
                &bi.by_trajectory[a * CHUNKS + k],
                &bj.by_trajectory[b * CHUNKS + k],
            ) >= sep2
            {
                continue;
            }
            let w1 = (w0 + self.chunk_s).min(t_to);
            if !self.window_separated(pair, si.legs_of(a), sj.legs_of(b), w0, w1) {
                return false;
            }
        }
        true
    }

    /// Fills a compatibility row: for every trajectory `b` of aircraft `j` whose bit is set in
    /// `mask`, sets the same bit of `out` when `b` is compatible with trajectory `a` of
    /// aircraft `i` (other bits of `out` are left alone). Returns the number of pairs decided.
    ///
    /// `mask` may be shorter than the set: the trajectories past it are not looked at.
    /// Same answers as [`Self::compatible`], faster on dense masks: the window boxes of all
    /// `b` are compared in one sequential pass per window, and only the windows where they
    /// touch get the exact test.
    pub fn fill_row(&self, i: usize, a: usize, j: usize, mask: &[u64], out: &mut [u64]) -> u64 {
        let pair = i * self.sets.len() + j;
        let live = &self.live[pair];
        let sep2 = self.sep2;
        // The mask may cover only a prefix of the set (the search cuts domains by cost).
        let len = self.sets[j].len().min(mask.len() * 64);
        let count: u64 = mask.iter().map(|w| u64::from(w.count_ones())).sum();
        if live.is_empty() {
            for (o, m) in out.iter_mut().zip(mask) {
                *o |= m;
            }
            return count;
        }
        if count * 8 < len as u64 {
            for (w, &m) in mask.iter().enumerate() {
                let mut bits = m;
                while bits != 0 {
                    let b = w * 64 + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    if self.compatible(i, a, j, b) {
                        out[w] |= 1u64 << (b % 64);
                    }
                }
            }
            return count;
        }
        let (si, sj) = (self.sets[i], self.sets[j]);
        let te_a = si.t_exit_s[a];
        let te_b = &sj.t_exit_s[..len];
        let (bi, bj) = (&self.boxes[i], &self.boxes[j]);
        // touching[b]: the windows in which the boxes of a and b come within the minimum.
        let mut touching = vec![0u32; len];
        for &k in live {
            let k = k as usize;
            let w0 = k as f64 * self.chunk_s;
            let ba = bi.boxes[k * bi.len + a];
            let row = &bj.boxes[k * bj.len..k * bj.len + len];
            for ((t, bb), &te) in touching.iter_mut().zip(row).zip(te_b) {
                let near = box_gap2_f32(&ba, bb) < sep2 && (w0 < te_a || w0 < te);
                *t |= u32::from(near) << k;
            }
        }
        let legs_a = si.legs_of(a);
        for (w, &m) in mask.iter().enumerate() {
            let mut bits = m;
            while bits != 0 {
                let b = w * 64 + bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let mut windows = touching[b];
                let t_to = te_a.max(te_b[b]);
                let mut ok = true;
                while windows != 0 && ok {
                    let k = windows.trailing_zeros() as usize;
                    windows &= windows - 1;
                    let w0 = k as f64 * self.chunk_s;
                    let w1 = (w0 + self.chunk_s).min(t_to);
                    ok = self.window_separated(pair, legs_a, sj.legs_of(b), w0, w1);
                }
                if ok {
                    out[w] |= 1u64 << (b % 64);
                }
            }
        }
        count
    }

    /// The exact minimum distance between two trajectories of different aircraft.
    pub fn min_distance_nm(&self, i: usize, a: usize, j: usize, b: usize) -> f64 {
        min_distance_nm(self.sets[i].get(a), self.sets[j].get(b), self.vert_ft)
    }
}

/// True when the level bands of two aircraft (from their level to their cleared level) stay
/// `vert_ft` apart: they can never be vertically too close (a zero minimum separates nobody).
fn bands_apart(conflict: &Conflict, i: usize, j: usize, vert_ft: f64) -> bool {
    vert_ft > 0.0 && conflict.vertical_gap_ft(i, j) >= vert_ft
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Minima for level legs at one altitude: only the horizontal one matters.
    fn horizontal(nm: f64) -> SeparationMinima {
        SeparationMinima {
            horizontal_nm: nm,
            vertical_ft: 1000.0,
        }
    }

    fn leg(t0: f64, x: f64, y: f64, heading: f64, v: f64, a: f64) -> Leg {
        Leg {
            t0_s: t0,
            start: PointNm::new(x, y),
            dir: crate::geometry::direction_of_heading(heading),
            v0_kt: v,
            a_kt_per_s: a,
            wind_kt: VectorNm::zeros(),
            alt_ft: 35_000.0,
            rate_fpm: 0.0,
            buffer_nm: 0.0,
            band: crate::trajectory::VerticalBand::NONE,
        }
    }

    /// A random piecewise trajectory: up to 4 legs, continuous, speeds positive.
    fn random_legs(x: f64, y: f64, pieces: Vec<(f64, f64, f64)>, v0: f64) -> (Vec<Leg>, f64) {
        let mut legs = Vec::new();
        let mut t = 0.0;
        let mut p = PointNm::new(x, y);
        let mut v = v0;
        for (dur, heading, a) in pieces {
            // Keep the speed positive through the leg.
            let a = if v + a * dur < 50.0 { 0.0 } else { a };
            let l = leg(t, p.x, p.y, heading, v, a);
            p = l.position_at(t + dur);
            v = l.speed_at(t + dur);
            legs.push(l);
            t += dur;
        }
        (legs, t)
    }

    fn reference_min(a: &[Leg], b: &[Leg], t_end: f64, steps: usize) -> f64 {
        let ta = TrajectoryRef {
            legs: a,
            orders: &[],
            t_exit_s: t_end,
            fuel_kg: 0.0,
        };
        let tb = TrajectoryRef {
            legs: b,
            orders: &[],
            t_exit_s: t_end,
            fuel_kg: 0.0,
        };
        (0..=steps)
            .map(|k| {
                let t = t_end * k as f64 / steps as f64;
                (ta.position_at(t) - tb.position_at(t)).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// True when two legs are vertically closer than `vert_ft` at `t`, by the definition:
    /// each at its altitude, or anywhere in its band.
    fn close_at(a: &Leg, b: &Leg, t: f64, vert_ft: f64) -> bool {
        let extent = |l: &Leg| {
            l.band.range_ft().unwrap_or_else(|| {
                let z = l.altitude_at(t);
                (z, z)
            })
        };
        let ((lo_a, hi_a), (lo_b, hi_b)) = (extent(a), extent(b));
        (lo_a - hi_b).max(lo_b - hi_a) < vert_ft
    }

    /// A band for a random leg: `(low, width)`.
    fn any_band() -> impl Strategy<Value = Option<(f64, f64)>> {
        prop::option::weighted(0.3, (33_000.0..37_000.0f64, 0.0..3_000.0f64))
    }

    /// (duration, heading, accel, rate, band) of a random leg.
    type Piece3d = (f64, f64, f64, f64, Option<(f64, f64)>);

    /// Legs with a wind and vertical rates.
    fn random_legs_3d(
        start: (f64, f64, f64),
        pieces: Vec<Piece3d>,
        v0: f64,
        wind_kt: VectorNm,
    ) -> (Vec<Leg>, f64) {
        let mut legs = Vec::new();
        let (mut t, mut v) = (0.0, v0);
        let (mut p, mut alt) = (PointNm::new(start.0, start.1), start.2);
        for (dur, heading, a, rate, band) in pieces {
            let a = if v + a * dur < 150.0 { 0.0 } else { a };
            let l = Leg {
                wind_kt,
                alt_ft: alt,
                rate_fpm: rate,
                band: band.map_or(crate::trajectory::VerticalBand::NONE, |(lo, w)| {
                    crate::trajectory::VerticalBand::between(lo, lo + w)
                }),
                ..leg(t, p.x, p.y, heading, v, a)
            };
            p = l.position_at(t + dur);
            v = l.speed_at(t + dur);
            alt = l.altitude_at(t + dur);
            legs.push(l);
            t += dur;
        }
        (legs, t)
    }

    proptest! {
        /// In 3-D with wind and level changes' bands, the exact minimum (horizontal distance
        /// while vertically closer than the minimum) matches dense sampling of the same
        /// definition.
        #[test]
        fn exact_3d_min_matches_dense_sampling(
            a0 in (-30.0..30.0f64, -30.0..30.0f64, 33_000.0..37_000.0f64),
            b0 in (-30.0..30.0f64, -30.0..30.0f64, 33_000.0..37_000.0f64),
            pa in prop::collection::vec(
                (20.0..200.0f64, 0.0..360.0f64, -1.0..1.0f64, -2_000.0..2_000.0f64, any_band()),
                1..4),
            pb in prop::collection::vec(
                (20.0..200.0f64, 0.0..360.0f64, -1.0..1.0f64, -2_000.0..2_000.0f64, any_band()),
                1..4),
            wind in (-120.0..120.0f64, -120.0..120.0f64),
        ) {
            let w = VectorNm::new(wind.0, wind.1);
            let (la, ea) = random_legs_3d(a0, pa, 430.0, w);
            let (lb, eb) = random_legs_3d(b0, pb, 450.0, w);
            let t_end = ea.max(eb);
            let ta = TrajectoryRef { legs: &la, orders: &[], t_exit_s: t_end, fuel_kg: 0.0 };
            let tb = TrajectoryRef { legs: &lb, orders: &[], t_exit_s: t_end, fuel_kg: 0.0 };
            let exact = min_distance_nm(ta, tb, 1000.0);
            let steps = 40_000;
            let mut sampled = f64::INFINITY;
            for k in 0..=steps {
                let t = t_end * k as f64 / steps as f64;
                if close_at(ta.leg_at(t), tb.leg_at(t), t, 1000.0) {
                    sampled = sampled.min((ta.position_at(t) - tb.position_at(t)).norm());
                }
            }
            // The exact value is never above what sampling sees; sampling misses at most a
            // step's worth of relative motion (closing speed <= ~1300 kt).
            prop_assert!(exact <= sampled + 1e-9, "exact {exact} > sampled {sampled}");
            if sampled.is_finite() {
                let step_nm = t_end / steps as f64 * 1300.0 / 3600.0;
                // Where the vertical distance crosses the minimum, a stretch shorter than a
                // step may be unseen by sampling: the upper check holds away from crossings.
                prop_assert!(sampled - exact <= step_nm + 1e-6 || vertical_edge(&ta, &tb, 1000.0),
                    "exact {exact} vs sampled {sampled}");
            }
        }
    }

    /// True when the pair's vertical distance crosses the minimum: the sampled minimum may then
    /// sit far from the exact one at the crossing instant, by up to the distance covered in
    /// the step around it.
    fn vertical_edge(a: &TrajectoryRef<'_>, b: &TrajectoryRef<'_>, vert_ft: f64) -> bool {
        let n = 2_000;
        let t_end = a.t_exit_s;
        let close = |t: f64| close_at(a.leg_at(t), b.leg_at(t), t, vert_ft);
        (1..=n)
            .any(|k| close(t_end * (k - 1) as f64 / n as f64) != close(t_end * k as f64 / n as f64))
    }

    #[test]
    fn head_on_meets() {
        let a = [leg(0.0, -10.0, 0.0, 90.0, 360.0, 0.0)];
        let b = [leg(0.0, 10.0, 1.0, 270.0, 360.0, 0.0)];
        let ta = TrajectoryRef {
            legs: &a,
            orders: &[],
            t_exit_s: 200.0,
            fuel_kg: 0.0,
        };
        let tb = TrajectoryRef {
            legs: &b,
            orders: &[],
            t_exit_s: 200.0,
            fuel_kg: 0.0,
        };
        assert!((min_distance_nm(ta, tb, 1000.0) - 1.0).abs() < 1e-12);
        assert!(!separated(ta, tb, horizontal(5.0)));
        assert!(separated(ta, tb, horizontal(0.9)));
    }

    #[test]
    fn closest_approach_between_samples_is_found() {
        // Crossing at 600 kt closing speed: a 1 s sampler would miss the 0.01 NM minimum.
        let a = [leg(0.0, -10.0, 0.0, 90.0, 450.0, 0.0)];
        let b = [leg(0.0, 10.0, 0.01, 270.0, 450.0, 0.0)];
        let ta = TrajectoryRef {
            legs: &a,
            orders: &[],
            t_exit_s: 100.0,
            fuel_kg: 0.0,
        };
        let tb = TrajectoryRef {
            legs: &b,
            orders: &[],
            t_exit_s: 100.0,
            fuel_kg: 0.0,
        };
        assert!((min_distance_nm(ta, tb, 1000.0) - 0.01).abs() < 1e-9);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(150))]
        #[test]
        fn exact_min_matches_dense_sampling(
            xa in -30.0f64..30.0, ya in -30.0f64..30.0, xb in -30.0f64..30.0, yb in -30.0f64..30.0,
            va in 300.0f64..500.0, vb in 300.0f64..500.0,
            pa in proptest::collection::vec((10.0f64..120.0, 0.0f64..360.0, -1.0f64..1.0), 1..4),
            pb in proptest::collection::vec((10.0f64..120.0, 0.0f64..360.0, -1.0f64..1.0), 1..4),
        ) {
            let (la, ea) = random_legs(xa, ya, pa, va);
            let (lb, eb) = random_legs(xb, yb, pb, vb);
            let t_end = ea.max(eb);
            let ta = TrajectoryRef { legs: &la, orders: &[], t_exit_s: t_end, fuel_kg: 0.0 };
            let tb = TrajectoryRef { legs: &lb, orders: &[], t_exit_s: t_end, fuel_kg: 0.0 };
            let exact = min_distance_nm(ta, tb, 1000.0);
            // Dense sampling: the true minimum is between the sampled one and the sampled
            // one minus the largest relative motion in half a step.
            let steps = 100_000;
            let sampled = reference_min(&la, &lb, t_end, steps);
            let half_step_motion = 2.0 * 600.0 / 3600.0 * (t_end / steps as f64) / 2.0;
            prop_assert!(exact <= sampled + 1e-6, "exact {exact} > sampled {sampled}");
            prop_assert!(exact >= sampled - half_step_motion - 1e-6,
                "exact {exact} far below sampled {sampled}");
            // Refine around the sampled minimum: the exact value is met to 1e-6 NM.
            let fine = golden_refine(&ta, &tb, t_end);
            prop_assert!((exact - fine).abs() < 1e-6 || exact < fine,
                "exact {exact} vs refined {fine}");
        }
    }

    /// The prefiltered predicate and the batched rows agree with the exact distance.
    #[test]
    fn compatible_and_rows_match_the_exact_distance() {
        use crate::model::{Conflict, Limits};
        use crate::scenario::{self, Noise};
        use crate::trajectory::{generate, Discretisation};
        for (seed, spec) in [
            (1, scenario::roundabout(3, 1, Noise::PAPER)),
            (2, scenario::crossing_flows(4, 2, Noise::PAPER)),
            (3, scenario::overtake(3, Noise::PAPER)),
            (4, flown(scenario::crossing_flows(4, 4, Noise::PAPER))),
            (5, flown(scenario::roundabout(3, 5, Noise::PAPER))),
        ] {
            let c = Conflict::new(&spec, &Limits::default()).expect("valid");
            let sets: Vec<_> = c
                .aircraft
                .iter()
                .map(|a| {
                    generate(
                        a,
                        &c.zones,
                        &c.wind,
                        &c.execution,
                        &Discretisation::new(3, 2, 1),
                        &|| false,
                    )
                    .set
                })
                .collect();
            let sep = Separation::new(&c, sets.iter().collect(), 5.0);
            let n = sets.len();
            for i in 0..n {
                for j in 0..n {
                    if i == j {
                        continue;
                    }
                    let step = 1 + sets[i].len() / 40;
                    for a in (0..sets[i].len()).step_by(step) {
                        let len = sets[j].len();
                        let mut mask = vec![u64::MAX; len.div_ceil(64)];
                        if len % 64 != 0 {
                            mask[len / 64] = (1u64 << (len % 64)) - 1;
                        }
                        let mut out = vec![0u64; mask.len()];
                        sep.fill_row(i, a, j, &mask, &mut out);
                        for b in 0..len {
                            let (ta, tb) = (sets[i].get(a), sets[j].get(b));
                            let flown = min_flown_distance_nm(ta, tb, 1000.0);
                            let exact = flown >= 5.0;
                            if b % 16 == 0 {
                                assert!(flown <= sampled_flown_min(&ta, &tb) + 1e-9);
                            }
                            let fast = sep.compatible(i, a, j, b);
                            let row = out[b / 64] >> (b % 64) & 1 == 1;
                            assert_eq!(fast, exact, "seed {seed} {i}/{a} {j}/{b}");
                            assert_eq!(row, exact, "row, seed {seed} {i}/{a} {j}/{b}");
                        }
                    }
                }
            }
        }
    }

    /// The conflict as flown by real pilots: orders from 30 s, up to 10 s late, 25-degree
    /// turns.
    fn flown(mut spec: crate::model::ConflictSpec) -> crate::model::ConflictSpec {
        spec.execution = crate::model::ExecutionSpec {
            earliest_order_s: 30.0,
            execution_delay_s: 10.0,
            bank_deg: Some(25.0),
        };
        spec
    }

    /// With vertical orders (issue 13) the trajectories of one aircraft fly different
    /// vertical profiles: the prefiltered predicate still agrees with the exact distance,
    /// and the exact distance with dense sampling, on every sampled pair of a head-on at one
    /// level and a crossing over three levels with a climber.
    #[test]
    fn vertical_profiles_stay_exact() {
        use crate::model::{Conflict, LevelsSpec, Limits, MotionSpec};
        use crate::trajectory::{generate, Discretisation};
        let mut head_on = crate::model::tests::crossing_spec();
        head_on.aircraft[1].position = crate::model::tests::plane(40.0, 0.5);
        head_on.aircraft[1].exit = crate::model::tests::plane(-40.0, 0.5);
        let mut layered = crate::model::tests::crossing_spec();
        layered.aircraft[1].altitude_ft = 33_000.0;
        layered.aircraft[1].motion = MotionSpec {
            vertical_rate_fpm: Some(1_500.0),
            cleared_level_ft: Some(37_000.0),
            ..MotionSpec::default()
        };
        let mut checked = 0;
        for mut spec in [head_on, layered] {
            spec.levels = Some(LevelsSpec::default());
            let c = Conflict::new(&spec, &Limits::default()).expect("valid");
            let sets: Vec<_> = c
                .aircraft
                .iter()
                .map(|a| {
                    let d = Discretisation::new(3, 2, 1);
                    generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false).set
                })
                .collect();
            assert!(sets[0].orders.iter().any(|o| o.is_vertical()));
            // The solver's vertical test (`instance::SOLVER_MARGIN_FT`): adjacent levels
            // 1,000 ft apart are separated whatever the rounding along a climb.
            let vert_ft = 1000.0 + crate::instance::SOLVER_MARGIN_FT;
            let minima = SeparationMinima {
                horizontal_nm: 5.0,
                vertical_ft: vert_ft,
            };
            let sep = Separation::with_minima(&c, sets.iter().collect(), minima);
            let (n0, n1) = (sets[0].len(), sets[1].len());
            for a in (0..n0).step_by(1 + n0 / 20) {
                for b in (0..n1).step_by(1 + n1 / 20) {
                    let (ta, tb) = (sets[0].get(a), sets[1].get(b));
                    let exact = min_distance_nm(ta, tb, vert_ft);
                    assert_eq!(sep.compatible(0, a, 1, b), exact >= 5.0, "{a}/{b}");
                    let t_end = ta.t_exit_s.max(tb.t_exit_s);
                    let steps = 20_000;
                    let mut sampled = f64::INFINITY;
                    for k in 0..=steps {
                        let t = t_end * k as f64 / steps as f64;
                        if close_at(ta.leg_at(t), tb.leg_at(t), t, vert_ft) {
                            sampled = sampled.min((ta.position_at(t) - tb.position_at(t)).norm());
                        }
                    }
                    assert!(exact <= sampled + 1e-9, "{a}/{b}: {exact} > {sampled}");
                    let step_nm = t_end / steps as f64 * 1000.0 / 3600.0;
                    let edge = vertical_edge(
                        &TrajectoryRef {
                            t_exit_s: t_end,
                            ..ta
                        },
                        &TrajectoryRef {
                            t_exit_s: t_end,
                            ..tb
                        },
                        1000.0,
                    );
                    assert!(
                        !sampled.is_finite() || sampled - exact <= step_nm + 1e-6 || edge,
                        "{a}/{b}: exact {exact} vs sampled {sampled}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked > 300, "{checked}");
    }

    /// Distance less both buffers, sampled every second while vertically within 1000 ft.
    fn sampled_flown_min(a: &TrajectoryRef<'_>, b: &TrajectoryRef<'_>) -> f64 {
        let t_end = a.t_exit_s.max(b.t_exit_s);
        (0..=t_end as usize)
            .map(|t| t as f64)
            .filter(|&t| close_at(a.leg_at(t), b.leg_at(t), t, 1000.0))
            .map(|t| {
                let d = (a.position_at(t) - b.position_at(t)).norm();
                d - a.leg_at(t).buffer_nm - b.leg_at(t).buffer_nm
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Minimum by dense sampling followed by local refinement (independent of the exact code).
    fn golden_refine(a: &TrajectoryRef<'_>, b: &TrajectoryRef<'_>, t_end: f64) -> f64 {
        let d = |t: f64| (a.position_at(t) - b.position_at(t)).norm();
        let steps = 20_000;
        let h = t_end / steps as f64;
        let mut best = f64::INFINITY;
        for k in 0..=steps {
            let t = k as f64 * h;
            if d(t) < best + 0.5 {
                // Ternary search within the neighbouring steps (d is unimodal at this scale
                // except at leg joints, which are sampled themselves).
                let (mut lo, mut hi) = ((t - h).max(0.0), (t + h).min(t_end));
                for _ in 0..100 {
                    let m1 = lo + (hi - lo) / 3.0;
                    let m2 = hi - (hi - lo) / 3.0;
                    if d(m1) < d(m2) {
                        hi = m2
                    } else {
                        lo = m1
                    }
                }
                best = best.min(d(lo)).min(d(t));
            }
        }
        for l in a.legs.iter().chain(b.legs.iter()) {
            if l.t0_s <= t_end {
                best = best.min(d(l.t0_s));
            }
        }
        best.min(d(t_end))
    }
}
