//! The paper's benchmarks (Section 4.1) as seeded generators of conflict requests: the
//! Roundabout (aircraft from all directions through a common centre), Crossing Flows (two
//! streams that intersect) and the Overtake (a fast aircraft behind a slow one on the same
//! track, the case the paper names as needing several manoeuvres). Each adds the paper's
//! noise on initial and final positions, speeds and performance. Same seed, same conflict.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::{direction_of_heading, PointNm, VectorNm};
use crate::model::performance::lookup;
use crate::model::{AircraftSpec, ConflictSpec, ExecutionSpec, MotionSpec, Position};

/// Noise amplitudes (uniform, symmetric).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    pub position_nm: f64,
    pub speed_pct: f64,
    pub performance_pct: f64,
}

impl Noise {
    pub const PAPER: Noise = Noise {
        position_nm: 2.0,
        speed_pct: 3.0,
        performance_pct: 5.0,
    };
    pub const NONE: Noise = Noise {
        position_nm: 0.0,
        speed_pct: 0.0,
        performance_pct: 0.0,
    };
}

/// The types drawn for benchmark aircraft: the medium jets that fill en-route sectors.
const TYPES: [&str; 6] = ["A320", "B738", "A321", "A20N", "B38M", "E190"];

struct Draw {
    rng: ChaCha8Rng,
    noise: Noise,
}

impl Draw {
    fn sym(&mut self, amplitude: f64) -> f64 {
        if amplitude == 0.0 {
            0.0
        } else {
            self.rng.random_range(-amplitude..=amplitude)
        }
    }

    fn aircraft(
        &mut self,
        callsign: String,
        start: PointNm,
        exit: PointNm,
        speed_frac: f64,
    ) -> AircraftSpec {
        let type_code = TYPES[self.rng.random_range(0..TYPES.len())];
        let mut perf = lookup(type_code).map(|t| t.performance());
        if let Some(p) = perf.as_mut() {
            let k = 1.0 + self.sym(self.noise.performance_pct) / 100.0;
            p.cruise_fuel_kg_per_s *= k;
            p.accel_kt_per_s *= 1.0 + self.sym(self.noise.performance_pct) / 100.0;
            p.decel_kt_per_s *= 1.0 + self.sym(self.noise.performance_pct) / 100.0;
        }
        let cruise = perf.map_or(450.0, |p| p.cruise_speed_kt);
        let speed = (cruise * speed_frac * (1.0 + self.sym(self.noise.speed_pct) / 100.0)).round();
        let jitter =
            |d: &mut Self| VectorNm::new(d.sym(d.noise.position_nm), d.sym(d.noise.position_nm));
        let start = start + jitter(self);
        let exit = exit + jitter(self);
        AircraftSpec {
            callsign,
            type_code: type_code.to_string(),
            position: Position::Plane(start),
            altitude_ft: 35_000.0,
            speed_kt: Some(speed),
            exit: Position::Plane(exit),
            exit_speed_kt: None,
            exit_by_s: None,
            performance: perf,
            motion: MotionSpec::default(),
        }
    }
}

fn spec(aircraft: Vec<AircraftSpec>) -> ConflictSpec {
    ConflictSpec {
        aircraft,
        separation_nm: ConflictSpec::DEFAULT_SEPARATION_NM,
        vertical_separation_ft: ConflictSpec::DEFAULT_VERTICAL_SEPARATION_FT,
        forbidden_zones: Vec::new(),
        wind: None,
        execution: ExecutionSpec::default(),
    }
}

/// Radius of the Roundabout's circle of starts and exits.
pub const ROUNDABOUT_RADIUS_NM: f64 = 60.0;

/// `n` aircraft evenly spread on a circle, each flying through the centre to the opposite side.
pub fn roundabout(n: usize, seed: u64, noise: Noise) -> ConflictSpec {
    let mut d = Draw {
        rng: ChaCha8Rng::seed_from_u64(seed),
        noise,
    };
    let aircraft = (0..n)
        .map(|k| {
            // A small offset keeps opposite aircraft of an even count from being exactly head-on
            // on the same line, as in the literature's version.
            let bearing = 360.0 * k as f64 / n as f64 + 360.0 / (4.0 * n as f64);
            let u = direction_of_heading(bearing).into_inner();
            d.aircraft(
                format!("RND{k:02}"),
                PointNm::from(u * ROUNDABOUT_RADIUS_NM),
                PointNm::from(u * -ROUNDABOUT_RADIUS_NM),
                1.0,
            )
        })
        .collect();
    spec(aircraft)
}

/// In-trail spacing within a Crossing Flows stream.
pub const CROSSING_SPACING_NM: f64 = 15.0;

/// Two streams at right angles, `n / 2` aircraft each (the first stream takes the odd one),
/// timed to reach the crossing together.
pub fn crossing_flows(n: usize, seed: u64, noise: Noise) -> ConflictSpec {
    let mut d = Draw {
        rng: ChaCha8Rng::seed_from_u64(seed),
        noise,
    };
    let east = n.div_ceil(2);
    let aircraft = (0..n)
        .map(|k| {
            let (stream, rank) = if k < east { (0, k) } else { (1, k - east) };
            let back =
                50.0 + CROSSING_SPACING_NM * rank as f64 + if stream == 1 { 3.0 } else { 0.0 };
            let (start, exit) = if stream == 0 {
                (PointNm::new(-back, 0.0), PointNm::new(60.0, 0.0))
            } else {
                (PointNm::new(0.0, -back), PointNm::new(0.0, 60.0))
            };
            d.aircraft(
                format!("{}{rank:02}", ["EST", "NTH"][stream]),
                start,
                exit,
                1.0,
            )
        })
        .collect();
    spec(aircraft)
}

/// A slow aircraft with a faster one 20 NM behind on the same track.
pub fn overtake(seed: u64, noise: Noise) -> ConflictSpec {
    let mut d = Draw {
        rng: ChaCha8Rng::seed_from_u64(seed),
        noise,
    };
    let mut slow = d.aircraft(
        "SLW01".into(),
        PointNm::new(-80.0, 0.0),
        PointNm::new(120.0, 0.0),
        0.93,
    );
    slow.type_code = "A320".into();
    let mut fast = d.aircraft(
        "FST02".into(),
        PointNm::new(-100.0, 0.0),
        PointNm::new(120.0, 0.0),
        1.0,
    );
    fast.type_code = "B789".into();
    for a in [&mut slow, &mut fast] {
        let base = lookup(&a.type_code).map(|t| t.performance());
        if let (Some(p), Some(b)) = (a.performance.as_mut(), base) {
            p.cruise_speed_kt = b.cruise_speed_kt;
            p.min_speed_kt = b.min_speed_kt;
            p.max_speed_kt = b.max_speed_kt;
            a.speed_kt =
                Some((b.cruise_speed_kt * if a.callsign == "SLW01" { 0.93 } else { 1.0 }).round());
        }
    }
    spec(vec![slow, fast])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};

    #[test]
    fn generators_are_valid_and_seeded() {
        for n in [2, 3, 4, 6, 8, 10, 20] {
            for seed in 0..5 {
                let limits = Limits { max_aircraft: 32 };
                Conflict::new(&roundabout(n, seed, Noise::PAPER), &limits).expect("roundabout");
                Conflict::new(&crossing_flows(n, seed, Noise::PAPER), &limits).expect("crossing");
            }
        }
        Conflict::new(&overtake(1, Noise::PAPER), &Limits::default()).expect("overtake");
        assert_eq!(
            roundabout(4, 7, Noise::PAPER),
            roundabout(4, 7, Noise::PAPER)
        );
        assert_ne!(
            roundabout(4, 7, Noise::PAPER),
            roundabout(4, 8, Noise::PAPER)
        );
    }
}
