//! The independent re-check of every advisory before it leaves the process.
//!
//! It reads only what is about to be sent, the [`AdvisoryDto`]'s breakpoints, and the request
//! it answers (callsigns, altitudes, separation minima), and proves that every pair of
//! aircraft that is not vertically separated stays at least `separation_nm` apart from
//! `t = 0` until the later of the two exits. It shares no code with
//! `lumberjack_core::separation` on purpose: the solver finds minima of a quartic exactly;
//! this module bounds the distance by sampling, a different method, so that one bug cannot
//! hide in both. It may not call into the core's search, separation or trajectory modules.
//!
//! The motion it checks is the one the wire promises: between two consecutive points a
//! straight line at constant acceleration (the speeds of the two points), and after the last
//! point straight on at the last speed and heading.
//!
//! The method. The time line of a pair is cut at every breakpoint of either aircraft. On each
//! piece both velocities are linear in time, so the relative speed is at most its larger value
//! at the piece's ends, `V`. The distance `d` is then `V`-Lipschitz: after a sample at `s`
//! with `d(s) >= sep`, no time before `s + (d(s) - sep) / V` can be closer than `sep`. The
//! check marches from sample to sample by that step (large far apart, small near a close
//! approach), so it never skips a violation, whatever its size or duration. A step below
//! [`MIN_STEP_S`] means the pair is within about `V * MIN_STEP_S` (at most ~1e-4 NM) of the
//! minimum: the advisory is refused as unproven rather than accepted. The solver keeps a
//! margin of 0.001 NM, ten times that, so a correct advisory passes.

use crate::wire::{AdvisoryDto, ConflictRequest, TrajectoryPointDto};

/// The smallest step of the march, seconds. At a closing speed of 1800 kt (0.5 NM/s) it
/// refuses pairs whose minimum is within 1e-4 NM of the limit.
pub const MIN_STEP_S: f64 = 2e-4;

/// Most samples for one advisory: bounds the time spent on adversarial input.
pub const MAX_SAMPLES: u64 = 20_000_000;

/// A breakpoint's position must be reachable from the previous one at the speeds given, to
/// this much (NM, plus a relative part): otherwise the points describe no single motion.
const CONSISTENCY_NM: f64 = 0.01;
const CONSISTENCY_REL: f64 = 1e-4;
/// The heading of a point must be that of the line to the next one, to this much (degrees),
/// when the line is long enough to have a direction.
const HEADING_TOLERANCE_DEG: f64 = 0.5;
/// Distances are kept this far above the minimum by the proof, to absorb float rounding.
const ROUNDING_NM: f64 = 1e-9;

/// What the check needs from the request.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifySpec {
    pub separation_nm: f64,
    pub vertical_separation_ft: f64,
    /// Callsign and altitude of each aircraft, in request order.
    pub aircraft: Vec<(String, f64)>,
}

impl VerifySpec {
    /// Defaults as documented in `api/openapi.yaml` (5 NM, 1000 ft).
    pub fn from_request(req: &ConflictRequest) -> Self {
        Self {
            separation_nm: req.separation_nm.unwrap_or(5.0),
            vertical_separation_ft: req.vertical_separation_ft.unwrap_or(1000.0),
            aircraft: req
                .aircraft
                .iter()
                .map(|a| (a.callsign.clone(), a.altitude_ft))
                .collect(),
        }
    }

    /// A pair at least the vertical minimum apart never conflicts (a zero minimum separates
    /// nobody).
    fn vertically_separated(&self, i: usize, j: usize) -> bool {
        let (ai, aj) = (self.aircraft[i].1, self.aircraft[j].1);
        self.vertical_separation_ft > 0.0 && (ai - aj).abs() >= self.vertical_separation_ft
    }
}

/// Why an advisory was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VerifyError {
    #[error("the advisory has {got} aircraft, the request {want}")]
    AircraftCount { got: usize, want: usize },
    #[error("aircraft {index} of the advisory is {got:?}, the request's is {want:?}")]
    Callsign {
        index: usize,
        got: String,
        want: String,
    },
    #[error("the trajectory of {callsign} is malformed: {reason}")]
    Malformed { callsign: String, reason: String },
    #[error("{a} and {b} are {dist_nm:.6} NM apart at t = {t_s:.3} s, below {sep_nm} NM")]
    TooClose {
        a: String,
        b: String,
        t_s: f64,
        dist_nm: f64,
        sep_nm: f64,
    },
    #[error(
        "{a} and {b} come within {dist_nm:.6} NM of the {sep_nm} NM minimum at t = {t_s:.3} s: \
         too close to the limit to prove"
    )]
    Unproven {
        a: String,
        b: String,
        t_s: f64,
        dist_nm: f64,
        sep_nm: f64,
    },
    #[error("the check needed more than {MAX_SAMPLES} samples")]
    TooCostly,
}

/// What a successful check saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verified {
    /// Pairs checked (not vertically separated).
    pub pairs: usize,
    /// The smallest distance sampled (an upper bound of the true minimum, and at least the
    /// separation); `None` without pairs.
    pub min_sampled_nm: Option<f64>,
    pub samples: u64,
}

/// One breakpoint, in NM and NM/s.
#[derive(Debug, Clone, Copy)]
struct Point {
    t: f64,
    x: f64,
    y: f64,
    /// Speed, NM/s.
    v: f64,
    /// Unit vector of the heading.
    hx: f64,
    hy: f64,
}

/// An aircraft's motion as the breakpoints describe it.
#[derive(Debug)]
struct Track {
    points: Vec<Point>,
    /// The later of the last point and the stated exit time.
    end_s: f64,
}

/// Position and velocity at a time.
#[derive(Debug, Clone, Copy)]
struct Motion {
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
}

impl Track {
    fn new(
        callsign: &str,
        traj: &[TrajectoryPointDto],
        exit_t_s: f64,
    ) -> Result<Self, VerifyError> {
        let bad = |reason: String| VerifyError::Malformed {
            callsign: callsign.to_string(),
            reason,
        };
        let first = traj.first().ok_or_else(|| bad("no points".into()))?;
        let mut points = Vec::with_capacity(traj.len());
        for (k, p) in traj.iter().enumerate() {
            let finite = [p.t_s, p.x_nm, p.y_nm, p.speed_kt, p.heading_deg]
                .iter()
                .all(|v| v.is_finite());
            if !finite {
                return Err(bad(format!(
                    "point {k} has a value that is not a finite number"
                )));
            }
            if p.speed_kt <= 0.0 || p.speed_kt >= 3000.0 {
                return Err(bad(format!("point {k} has speed {} kt", p.speed_kt)));
            }
            let h = p.heading_deg.to_radians();
            points.push(Point {
                t: p.t_s,
                x: p.x_nm,
                y: p.y_nm,
                v: p.speed_kt / 3600.0,
                // 0 = north (+y), 90 = east (+x).
                hx: h.sin(),
                hy: h.cos(),
            });
        }
        // Every value is finite from here on.
        if first.t_s.abs() > 1e-6 {
            return Err(bad(format!("starts at t = {} s, not 0", first.t_s)));
        }
        for (k, w) in points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let dt = b.t - a.t;
            if dt <= 1e-9 {
                return Err(bad(format!("point {} is not after point {k}", k + 1)));
            }
            let (dx, dy) = (b.x - a.x, b.y - a.y);
            let len = dx.hypot(dy);
            let flown = 0.5 * (a.v + b.v) * dt;
            if (len - flown).abs() > CONSISTENCY_NM + CONSISTENCY_REL * flown {
                return Err(bad(format!(
                    "points {k} and {} are {len:.4} NM apart but {flown:.4} NM are flown between \
                     them at the speeds given",
                    k + 1
                )));
            }
            if len > 0.1 {
                let cos = (dx * a.hx + dy * a.hy) / len;
                let cross = (a.hx * dy - a.hy * dx) / len;
                let off_deg = cross.atan2(cos).to_degrees().abs();
                if off_deg > HEADING_TOLERANCE_DEG {
                    return Err(bad(format!(
                        "point {k} heads {:.2} degrees off the line to point {}",
                        off_deg,
                        k + 1
                    )));
                }
            }
        }
        if !exit_t_s.is_finite() {
            return Err(bad("the exit time is not a finite number".into()));
        }
        let last_t = points.last().map_or(0.0, |p| p.t);
        Ok(Self {
            points,
            end_s: last_t.max(exit_t_s),
        })
    }

    /// The segment flown at times just after `t`: `k` for points `k..k+1`, or the index of the
    /// last point for the straight line after it.
    fn segment_after(&self, t: f64) -> usize {
        self.points.partition_point(|p| p.t <= t).saturating_sub(1)
    }

    /// The motion at `t` on segment `k` (times outside the segment extend its motion, which
    /// only happens by rounding at its ends).
    fn motion(&self, k: usize, t: f64) -> Motion {
        let a = self.points[k];
        match self.points.get(k + 1) {
            Some(&b) => {
                let dur = b.t - a.t;
                let tau = (t - a.t).clamp(0.0, dur);
                let acc = (b.v - a.v) / dur;
                // Along the line from a to b, at the constant acceleration of the two speeds;
                // scaled so that the motion ends exactly at b (the points are the truth, the
                // speeds agree with them to CONSISTENCY_NM).
                let flown = 0.5 * (a.v + b.v) * dur;
                let (dx, dy) = (b.x - a.x, b.y - a.y);
                let frac = (a.v * tau + 0.5 * acc * tau * tau) / flown;
                let rate = (a.v + acc * tau) / flown;
                Motion {
                    x: a.x + dx * frac,
                    y: a.y + dy * frac,
                    vx: dx * rate,
                    vy: dy * rate,
                }
            }
            None => {
                let dt = t - a.t;
                Motion {
                    x: a.x + a.hx * a.v * dt,
                    y: a.y + a.hy * a.v * dt,
                    vx: a.hx * a.v,
                    vy: a.hy * a.v,
                }
            }
        }
    }
}

/// Checks an advisory against the request it answers.
pub fn verify(spec: &VerifySpec, adv: &AdvisoryDto) -> Result<Verified, VerifyError> {
    if adv.aircraft.len() != spec.aircraft.len() {
        return Err(VerifyError::AircraftCount {
            got: adv.aircraft.len(),
            want: spec.aircraft.len(),
        });
    }
    let mut tracks = Vec::with_capacity(adv.aircraft.len());
    for (index, (a, (callsign, _))) in adv.aircraft.iter().zip(&spec.aircraft).enumerate() {
        if &a.callsign != callsign {
            return Err(VerifyError::Callsign {
                index,
                got: a.callsign.clone(),
                want: callsign.clone(),
            });
        }
        tracks.push(Track::new(&a.callsign, &a.trajectory, a.exit_t_s)?);
    }
    let sep = spec.separation_nm;
    let mut out = Verified {
        pairs: 0,
        min_sampled_nm: None,
        samples: 0,
    };
    for i in 0..tracks.len() {
        for j in (i + 1)..tracks.len() {
            if spec.vertically_separated(i, j) {
                continue;
            }
            out.pairs += 1;
            let min = check_pair(&tracks[i], &tracks[j], sep, &mut out.samples).map_err(|f| {
                let (a, b) = (spec.aircraft[i].0.clone(), spec.aircraft[j].0.clone());
                match f {
                    Failure::Below { t_s, dist_nm } => VerifyError::TooClose {
                        a,
                        b,
                        t_s,
                        dist_nm,
                        sep_nm: sep,
                    },
                    Failure::Unproven { t_s, dist_nm } => VerifyError::Unproven {
                        a,
                        b,
                        t_s,
                        dist_nm,
                        sep_nm: sep,
                    },
                    Failure::TooCostly => VerifyError::TooCostly,
                }
            })?;
            out.min_sampled_nm = Some(out.min_sampled_nm.map_or(min, |m| m.min(min)));
        }
    }
    Ok(out)
}

/// The first sample below `sep` in the next second of the piece, at [`MIN_STEP_S`] steps.
fn probe_ahead(
    a: &Track,
    b: &Track,
    (ka, kb): (usize, usize),
    from: f64,
    to: f64,
    sep: f64,
    samples: &mut u64,
) -> Option<Failure> {
    let end = to.min(from + 1.0);
    let mut k = 1.0;
    loop {
        let t = (from + k * MIN_STEP_S).min(end);
        *samples += 1;
        let (sa, sb) = (a.motion(ka, t), b.motion(kb, t));
        let d = (sa.x - sb.x).hypot(sa.y - sb.y);
        if d < sep {
            return Some(Failure::Below { t_s: t, dist_nm: d });
        }
        if t >= end {
            return None;
        }
        k += 1.0;
    }
}

enum Failure {
    Below { t_s: f64, dist_nm: f64 },
    Unproven { t_s: f64, dist_nm: f64 },
    TooCostly,
}

/// Proves `d(t) >= sep` on `[0, max(end_a, end_b)]`; returns the smallest sampled distance.
fn check_pair(a: &Track, b: &Track, sep: f64, samples: &mut u64) -> Result<f64, Failure> {
    let horizon = a.end_s.max(b.end_s);
    // Cut the time line at every breakpoint of either aircraft.
    let mut cuts: Vec<f64> = std::iter::once(0.0)
        .chain(a.points.iter().map(|p| p.t))
        .chain(b.points.iter().map(|p| p.t))
        .chain(std::iter::once(horizon))
        .filter(|t| (0.0..=horizon).contains(t))
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut min_seen = f64::INFINITY;
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let mid = 0.5 * (t0 + t1);
        let (ka, kb) = (a.segment_after(mid), b.segment_after(mid));
        let rel_speed = |t: f64| {
            let (sa, sb) = (a.motion(ka, t), b.motion(kb, t));
            (sa.vx - sb.vx).hypot(sa.vy - sb.vy)
        };
        // Both velocities are linear on the piece, so their difference is too: its norm is
        // largest at an end. Inflated a little against rounding.
        let v_max = rel_speed(t0).max(rel_speed(t1)) * (1.0 + 1e-9) + 1e-12;
        let mut t = t0;
        loop {
            *samples += 1;
            if *samples > MAX_SAMPLES {
                return Err(Failure::TooCostly);
            }
            let (sa, sb) = (a.motion(ka, t), b.motion(kb, t));
            let d = (sa.x - sb.x).hypot(sa.y - sb.y);
            min_seen = min_seen.min(d);
            if d < sep {
                return Err(Failure::Below { t_s: t, dist_nm: d });
            }
            if t >= t1 {
                break;
            }
            let step = (d - sep - ROUNDING_NM) / v_max;
            if step >= t1 - t {
                break;
            }
            // NaN when both the margin and the relative speed are zero.
            if step.is_nan() || step < MIN_STEP_S {
                // Refused either way; look a little ahead to say whether it is a plain
                // violation (the march only creeps towards the crossing point).
                return Err(probe_ahead(a, b, (ka, kb), t, t1, sep, samples)
                    .unwrap_or(Failure::Unproven { t_s: t, dist_nm: d }));
            }
            t += step;
        }
    }
    // A single instant (both tracks of one point at t = 0 and no horizon) still needs a sample.
    if cuts.len() < 2 {
        let (sa, sb) = (
            a.motion(a.segment_after(0.0), 0.0),
            b.motion(b.segment_after(0.0), 0.0),
        );
        let d = (sa.x - sb.x).hypot(sa.y - sb.y);
        *samples += 1;
        if d < sep {
            return Err(Failure::Below {
                t_s: 0.0,
                dist_nm: d,
            });
        }
        min_seen = min_seen.min(d);
    }
    Ok(min_seen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{
        AircraftAdvisoryDto, DiscretisationDto, ModelSourceName, PerformanceModelDto,
    };
    use proptest::prelude::*;

    /// A leg of a hand-built trajectory: heading, start speed, acceleration, duration.
    #[derive(Debug, Clone, Copy)]
    struct Leg {
        heading_deg: f64,
        v0_kt: f64,
        accel_kt_per_s: f64,
        dur_s: f64,
    }

    /// Flies the legs from `start` by direct kinematics (the oracle's own code).
    fn fly(start: (f64, f64), legs: &[Leg], t_s: f64) -> (f64, f64) {
        let (mut x, mut y, mut t0) = (start.0, start.1, 0.0);
        for (k, l) in legs.iter().enumerate() {
            let last = k + 1 == legs.len();
            let h = l.heading_deg.to_radians();
            let tau = if last {
                t_s - t0
            } else {
                (t_s - t0).min(l.dur_s)
            };
            // The last leg goes on at its final speed after its end.
            let (dist_nm, done) = if last && tau > l.dur_s {
                let v1 = l.v0_kt + l.accel_kt_per_s * l.dur_s;
                (
                    (l.v0_kt * l.dur_s
                        + 0.5 * l.accel_kt_per_s * l.dur_s.powi(2)
                        + v1 * (tau - l.dur_s))
                        / 3600.0,
                    true,
                )
            } else {
                (
                    (l.v0_kt * tau + 0.5 * l.accel_kt_per_s * tau * tau) / 3600.0,
                    tau < l.dur_s,
                )
            };
            x += h.sin() * dist_nm;
            y += h.cos() * dist_nm;
            if done || last {
                return (x, y);
            }
            t0 += l.dur_s;
        }
        (x, y)
    }

    /// Breakpoints of the legs: one per leg start and one at the end of the last leg (the
    /// exit), which keeps the last heading and reaches the last speed.
    fn breakpoints(start: (f64, f64), legs: &[Leg]) -> Vec<TrajectoryPointDto> {
        let mut out = Vec::new();
        let mut t = 0.0;
        for l in legs {
            let (x, y) = fly(start, legs, t);
            out.push(TrajectoryPointDto {
                t_s: t,
                x_nm: x,
                y_nm: y,
                speed_kt: l.v0_kt,
                heading_deg: l.heading_deg,
                lat_deg: None,
                lon_deg: None,
            });
            t += l.dur_s;
        }
        if let Some(l) = legs.last() {
            let (x, y) = fly(start, legs, t);
            out.push(TrajectoryPointDto {
                t_s: t,
                x_nm: x,
                y_nm: y,
                speed_kt: l.v0_kt + l.accel_kt_per_s * l.dur_s,
                heading_deg: l.heading_deg,
                lat_deg: None,
                lon_deg: None,
            });
        }
        out
    }

    fn advisory(tracks: &[(&str, Vec<TrajectoryPointDto>)]) -> AdvisoryDto {
        AdvisoryDto {
            seq: 1,
            elapsed_ms: 0,
            solver: "exact",
            discretisation: DiscretisationDto {
                segments: 1,
                max_orders: 0,
                granularity: 1,
            },
            proven_optimal: false,
            cost_g: 0,
            total_fuel_kg: 0.0,
            extra_fuel_kg: 0.0,
            min_separation_nm: None,
            aircraft: tracks
                .iter()
                .map(|(c, traj)| AircraftAdvisoryDto {
                    callsign: (*c).to_string(),
                    performance_model: PerformanceModelDto {
                        source: ModelSourceName::Type,
                        model: "A320".into(),
                    },
                    fuel_kg: 0.0,
                    extra_fuel_kg: 0.0,
                    exit_t_s: traj.last().map_or(0.0, |p| p.t_s),
                    orders: Vec::new(),
                    trajectory: traj.clone(),
                })
                .collect(),
        }
    }

    fn spec(sep: f64, alts: &[f64]) -> VerifySpec {
        VerifySpec {
            separation_nm: sep,
            vertical_separation_ft: 1000.0,
            aircraft: alts
                .iter()
                .enumerate()
                .map(|(i, &a)| (format!("AC{i}"), a))
                .collect(),
        }
    }

    fn straight(heading_deg: f64, speed_kt: f64, dur_s: f64) -> Vec<Leg> {
        vec![Leg {
            heading_deg,
            v0_kt: speed_kt,
            accel_kt_per_s: 0.0,
            dur_s,
        }]
    }

    /// Closest approach of two constant-velocity motions on [0, horizon], in closed form.
    fn linear_min(
        p: (f64, f64),
        wa: (f64, f64),
        q: (f64, f64),
        wb: (f64, f64),
        horizon: f64,
    ) -> f64 {
        let (rx, ry) = (p.0 - q.0, p.1 - q.1);
        let (wx, wy) = (wa.0 - wb.0, wa.1 - wb.1);
        let ww = wx * wx + wy * wy;
        let t = if ww > 0.0 {
            (-(rx * wx + ry * wy) / ww).clamp(0.0, horizon)
        } else {
            0.0
        };
        (rx + wx * t).hypot(ry + wy * t)
    }

    fn velocity(heading_deg: f64, speed_kt: f64) -> (f64, f64) {
        let h = heading_deg.to_radians();
        (h.sin() * speed_kt / 3600.0, h.cos() * speed_kt / 3600.0)
    }

    #[test]
    fn crossing_at_the_same_point_is_refused() {
        // Both reach (0, 0) at t = 320 s.
        let a = breakpoints((-40.0, 0.0), &straight(90.0, 450.0, 640.0));
        let b = breakpoints((0.0, -40.0), &straight(0.0, 450.0, 640.0));
        let e = verify(
            &spec(5.0, &[35000.0, 35000.0]),
            &advisory(&[("AC0", a.clone()), ("AC1", b.clone())]),
        )
        .expect_err("violation");
        match e {
            VerifyError::TooClose { t_s, dist_nm, .. } => {
                assert!(dist_nm < 5.0);
                assert!((250.0..400.0).contains(&t_s), "{t_s}");
            }
            other => panic!("{other}"),
        }
        // 1000 ft apart: vertically separated, nothing to check.
        let ok = verify(
            &spec(5.0, &[35000.0, 36000.0]),
            &advisory(&[("AC0", a), ("AC1", b)]),
        )
        .expect("separated");
        assert_eq!(ok.pairs, 0);
    }

    #[test]
    fn a_short_dip_between_samples_is_caught() {
        // Head-on at 1000 kt closure, passing 4.99 NM abeam: below 5 NM for well under 1 s.
        let a = breakpoints((-50.0, 0.0), &straight(90.0, 500.0, 720.0));
        let b = breakpoints((50.0, 4.99), &straight(270.0, 500.0, 720.0));
        let e = verify(
            &spec(5.0, &[35000.0, 35000.0]),
            &advisory(&[("AC0", a), ("AC1", b)]),
        );
        assert!(matches!(e, Err(VerifyError::TooClose { .. })), "{e:?}");
    }

    #[test]
    fn an_aircraft_that_has_left_still_counts() {
        // AC0 exits at t = 100 s and goes on straight; AC1 crosses its extension at t = 300 s.
        let a = breakpoints((0.0, 0.0), &straight(90.0, 360.0, 100.0));
        let b = breakpoints((30.0, -30.0), &straight(0.0, 360.0, 600.0));
        let e = verify(
            &spec(5.0, &[35000.0, 35000.0]),
            &advisory(&[("AC0", a), ("AC1", b)]),
        );
        assert!(matches!(e, Err(VerifyError::TooClose { .. })), "{e:?}");
    }

    #[test]
    fn malformed_trajectories_are_refused() {
        let mut a = breakpoints((0.0, 0.0), &straight(90.0, 400.0, 100.0));
        let b = breakpoints((0.0, 50.0), &straight(90.0, 400.0, 100.0));
        let s = spec(5.0, &[35000.0, 35000.0]);
        a[1].x_nm += 1.0; // not where the speed takes it
        assert!(matches!(
            verify(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())])),
            Err(VerifyError::Malformed { .. })
        ));
        a[1].x_nm -= 1.0;
        a[0].heading_deg = 80.0; // not the line's heading
        assert!(matches!(
            verify(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())])),
            Err(VerifyError::Malformed { .. })
        ));
        a[0].heading_deg = 90.0;
        a[1].t_s = 0.0;
        assert!(matches!(
            verify(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())])),
            Err(VerifyError::Malformed { .. })
        ));
        a[1].t_s = 100.0;
        a[0].speed_kt = f64::NAN;
        assert!(matches!(
            verify(&s, &advisory(&[("AC0", a.clone()), ("AC1", b.clone())])),
            Err(VerifyError::Malformed { .. })
        ));
        assert!(matches!(
            verify(&s, &advisory(&[("AC0", b.clone())])),
            Err(VerifyError::AircraftCount { .. })
        ));
        assert!(matches!(
            verify(&s, &advisory(&[("AC1", b.clone()), ("AC0", b)])),
            Err(VerifyError::Callsign { .. })
        ));
    }

    /// Every advisory the real driver emits on the shipped examples passes, with the
    /// solver's margin to spare.
    #[test]
    fn real_advisories_of_every_example_pass() {
        use lumberjack_core::anytime::{solve_anytime, AnytimeConfig, Improvement, Sink};
        use lumberjack_core::model::Limits;
        use lumberjack_core::search::Budget;
        use std::sync::Mutex;

        struct Collect(Mutex<Vec<AdvisoryDto>>);
        impl Sink for Collect {
            fn improvement(&self, i: &Improvement) {
                let mut got = self.0.lock().expect("lock");
                let seq = got.len() as u64 + 1;
                got.push(AdvisoryDto {
                    seq,
                    ..AdvisoryDto::from_improvement(i)
                });
            }
        }
        for e in crate::examples::EXAMPLES {
            let req = crate::wire::parse_conflict(e.json.as_bytes()).expect("example");
            let conflict = req.to_conflict(&Limits::default()).expect("valid");
            let sink = Collect(Mutex::new(Vec::new()));
            let cfg = AnytimeConfig {
                ladder: lumberjack_core::anytime::default_ladder()
                    .into_iter()
                    .take(6)
                    .collect(),
                ..AnytimeConfig::default()
            };
            solve_anytime(
                &conflict,
                &cfg,
                &Budget::unlimited().with_step_limit(200_000),
                &sink,
            );
            let spec = VerifySpec::from_request(&req);
            let advisories = sink.0.into_inner().expect("lock");
            assert!(!advisories.is_empty(), "{}", e.name);
            for adv in &advisories {
                let v = verify(&spec, adv)
                    .unwrap_or_else(|err| panic!("{} seq {}: {err}", e.name, adv.seq));
                // Sampled distances are distances of the same motion: never below the
                // solver's exact minimum (up to the rounding of the breakpoints).
                if let (Some(sampled), Some(exact)) = (v.min_sampled_nm, adv.min_separation_nm) {
                    assert!(sampled >= exact - 1e-6, "{}: {sampled} vs {exact}", e.name);
                }
            }
        }
    }

    fn leg() -> impl Strategy<Value = Leg> {
        (0.0..360.0f64, 250.0..520.0f64, -1.0..1.0f64, 5.0..200.0f64).prop_map(|(h, v, a, d)| Leg {
            heading_deg: h,
            v0_kt: v,
            // Keep the speed positive over the leg.
            accel_kt_per_s: if v + a * d < 150.0 { 0.0 } else { a },
            dur_s: d,
        })
    }

    /// Legs chained so that each starts at the previous one's final speed.
    fn chained(legs: Vec<Leg>) -> Vec<Leg> {
        let mut out: Vec<Leg> = Vec::with_capacity(legs.len());
        for mut l in legs {
            if let Some(p) = out.last() {
                l.v0_kt = p.v0_kt + p.accel_kt_per_s * p.dur_s;
                if l.v0_kt + l.accel_kt_per_s * l.dur_s < 150.0 {
                    l.accel_kt_per_s = 0.0;
                }
            }
            out.push(l);
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Straight, constant-speed pairs against the closed-form closest approach: a pair
        /// 0.001 NM above the minimum passes, one 1e-6 NM below it is refused.
        #[test]
        fn straight_pairs_match_the_closed_form(
            pa in (-60.0..60.0f64, -60.0..60.0f64), ha in 0.0..360.0f64, va in 200.0..520.0f64,
            pb in (-60.0..60.0f64, -60.0..60.0f64), hb in 0.0..360.0f64, vb in 200.0..520.0f64,
            da in 60.0..900.0f64, db in 60.0..900.0f64,
        ) {
            let a = breakpoints(pa, &straight(ha, va, da));
            let b = breakpoints(pb, &straight(hb, vb, db));
            let min = linear_min(pa, velocity(ha, va), pb, velocity(hb, vb), da.max(db));
            prop_assume!(min > 0.01);
            let adv = advisory(&[("AC0", a), ("AC1", b)]);
            let alts = [35000.0, 35000.0];
            prop_assert!(verify(&spec(min - 0.001, &alts), &adv).is_ok());
            prop_assert!(verify(&spec(min + 1e-6, &alts), &adv).is_err());
        }

        /// Turning, accelerating pairs against a dense sampling of the oracle's own
        /// kinematics: whatever the check accepts is separated at every sample, and what is
        /// separated with 0.01 NM to spare is accepted.
        #[test]
        fn never_accepts_a_violation(
            pa in (-40.0..40.0f64, -40.0..40.0f64), la in prop::collection::vec(leg(), 1..4),
            pb in (-40.0..40.0f64, -40.0..40.0f64), lb in prop::collection::vec(leg(), 1..4),
            offset in -0.05..0.05f64,
        ) {
            let (la, lb) = (chained(la), chained(lb));
            let end = |legs: &[Leg]| legs.iter().map(|l| l.dur_s).sum::<f64>();
            let horizon = end(&la).max(end(&lb));
            let steps = (horizon / 0.005).ceil() as usize;
            let oracle_min = (0..=steps)
                .map(|k| {
                    let t = (k as f64 * 0.005).min(horizon);
                    let (p, q) = (fly(pa, &la, t), fly(pb, &lb, t));
                    (p.0 - q.0).hypot(p.1 - q.1)
                })
                .fold(f64::INFINITY, f64::min);
            prop_assume!(oracle_min > 0.1);
            let sep = oracle_min + offset;
            let adv = advisory(&[("AC0", breakpoints(pa, &la)), ("AC1", breakpoints(pb, &lb))]);
            let r = verify(&spec(sep, &[35000.0, 35000.0]), &adv);
            if r.is_ok() {
                prop_assert!(oracle_min >= sep - 1e-9, "accepted {sep}, sampled {oracle_min}");
            }
            // 5 ms sampling can miss a dip of at most 0.5 NM/s * 2.5 ms.
            if oracle_min - 0.0013 >= sep + 0.01 {
                prop_assert!(r.is_ok(), "{r:?}");
            }
        }
    }
}
