//! The paper's benchmarks (Section 4.1) as seeded generators of conflict requests: the
//! Roundabout (aircraft from all directions through a common centre), Crossing Flows (two
//! streams that intersect) and the Overtake (a fast aircraft behind a slow one on the same
//! track, the case the paper names as needing several manoeuvres). Each adds the paper's
//! noise on initial and final positions, speeds and performance. Same seed, same conflict.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::{direction_of_heading, PointNm, VectorNm};
use crate::model::performance::lookup;
use crate::model::{
    AircraftSpec, ConflictSpec, ExecutionSpec, MotionSpec, Position, WindSpec, WindSpecs,
};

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
            mass_kg: None,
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
        levels: None,
        order_weights: Default::default(),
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

/// Which version of a benchmark to generate (`lumberjack bench --profile`).
///
/// `Realistic` (the default) is the service's: the type table's speed envelope at FL350
/// (0.80 to 1.07 of cruise speed, so that most speed orders are illegal), the model's due
/// time (25 % slack), and the Crossing Flows' second stream [`CROSSING_OFFSET_NM`] further
/// back. `Paper` reproduces the paper's instances (Section 4.1, Tables 1 and 2) as closely
/// as this generator can: the two streams timed to meet at the crossing, and every
/// aircraft's performance given explicitly (the request's own figures, the type table left
/// alone) with the envelope and due time of [`PaperShape::ROUNDABOUT`] or
/// [`PaperShape::CROSSING_FLOWS`], which give the paper's counts of legal trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Profile {
    #[default]
    Realistic,
    Paper,
}

impl Profile {
    pub const ALL: [Profile; 2] = [Profile::Realistic, Profile::Paper];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Realistic => "realistic",
            Profile::Paper => "paper",
        }
    }

    /// The fuel model of the profile: the paper's for `paper`, the tables otherwise.
    pub fn fuel_model(self) -> crate::model::FuelModel {
        match self {
            Profile::Realistic => crate::model::FuelModel::Tables,
            Profile::Paper => crate::model::FuelModel::Paper,
        }
    }
}

impl std::str::FromStr for Profile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Profile::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown profile '{s}': expected realistic or paper"))
    }
}

/// How the paper profile shapes an aircraft: its speed envelope as fractions of its cruise
/// speed, and its due time at the exit as a multiple of its direct flight time.
///
/// The paper does not give its envelope or its due time; these were fitted to its counts
/// (`lumberjack bench table1 --profile paper`, docs/benchmarks.md). Its Crossing Flows keep
/// about 80 % of the orders at every step (Table 2), its Roundabout about 55 % (Table 1)
/// with the same manoeuvres: a wide envelope alone gives the first, and only a due time
/// that binds (with the room to catch up by speeding up) cuts the Roundabout's down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperShape {
    pub min_speed_frac: f64,
    pub max_speed_frac: f64,
    /// `None`: the model's default due time.
    pub due_factor: Option<f64>,
}

impl PaperShape {
    /// Table 1's Roundabout: within 22 % of every row, 15 % of five of the nine (our counts
    /// grow more slowly with `p` than the paper's, whatever the envelope and due time).
    pub const ROUNDABOUT: PaperShape = PaperShape {
        min_speed_frac: 0.5,
        max_speed_frac: 1.125,
        due_factor: Some(1.02),
    };
    /// Table 2's Crossing Flows: within 10 % of every row.
    pub const CROSSING_FLOWS: PaperShape = PaperShape {
        min_speed_frac: 0.6,
        max_speed_frac: 1.25,
        due_factor: None,
    };

    /// Gives `a` this envelope (around its type's cruise speed) and due time.
    fn apply(&self, a: &mut AircraftSpec) {
        if let Some(p) = a.performance.as_mut() {
            p.min_speed_kt = (self.min_speed_frac * p.cruise_speed_kt).round();
            p.max_speed_kt = (self.max_speed_frac * p.cruise_speed_kt).round();
        }
        if let (Some(f), Some(v_kt), Position::Plane(s), Position::Plane(e)) =
            (self.due_factor, a.speed_kt, a.position, a.exit)
        {
            a.exit_by_s = Some((f * (e - s).norm() * 3600.0 / v_kt).round());
        }
    }
}

/// The paper's three benchmark conflicts, by name (`lumberjack scenario KIND`, and the
/// property tests that draw instances from them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Benchmark {
    Roundabout,
    CrossingFlows,
    /// Always two aircraft.
    Overtake,
}

impl Benchmark {
    pub const ALL: [Benchmark; 3] = [
        Benchmark::Roundabout,
        Benchmark::CrossingFlows,
        Benchmark::Overtake,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Benchmark::Roundabout => "roundabout",
            Benchmark::CrossingFlows => "crossing",
            Benchmark::Overtake => "overtake",
        }
    }

    /// Its conflict of `n` aircraft (the Overtake has two whatever `n`), seeded.
    pub fn spec_in(self, profile: Profile, n: usize, seed: u64, noise: Noise) -> ConflictSpec {
        match self {
            Benchmark::Roundabout => roundabout_in(profile, n, seed, noise),
            Benchmark::CrossingFlows => crossing_flows_in(profile, n, seed, noise),
            Benchmark::Overtake => overtake(seed, noise),
        }
    }

    /// [`Benchmark::spec_in`] the realistic profile with the paper's noise: what the property
    /// tests draw (`Benchmark::ALL[k]` for a drawn `k`).
    pub fn spec(self, n: usize, seed: u64) -> ConflictSpec {
        self.spec_in(Profile::Realistic, n, seed, Noise::PAPER)
    }
}

impl std::str::FromStr for Benchmark {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Benchmark::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| {
                format!("unknown scenario '{s}': expected roundabout, crossing or overtake")
            })
    }
}

/// The Roundabout of `profile`.
pub fn roundabout_in(profile: Profile, n: usize, seed: u64, noise: Noise) -> ConflictSpec {
    let mut c = roundabout(n, seed, noise);
    if profile == Profile::Paper {
        c.aircraft
            .iter_mut()
            .for_each(|a| PaperShape::ROUNDABOUT.apply(a));
    }
    c
}

/// The Crossing Flows of `profile`.
pub fn crossing_flows_in(profile: Profile, n: usize, seed: u64, noise: Noise) -> ConflictSpec {
    match profile {
        Profile::Realistic => crossing_flows(n, seed, noise),
        Profile::Paper => {
            let mut c = crossing_flows_offset(n, seed, noise, 0.0);
            c.aircraft
                .iter_mut()
                .for_each(|a| PaperShape::CROSSING_FLOWS.apply(a));
            c
        }
    }
}

/// The realistic Crossing Flows' second stream starts this much further back, so that the
/// flows do not meet head to head at the crossing (the paper's do).
pub const CROSSING_OFFSET_NM: f64 = 3.0;

/// In-trail spacing within a Crossing Flows stream.
pub const CROSSING_SPACING_NM: f64 = 15.0;

/// Two streams at right angles, `n / 2` aircraft each (the first stream takes the odd one),
/// timed to reach the crossing together.
pub fn crossing_flows(n: usize, seed: u64, noise: Noise) -> ConflictSpec {
    crossing_flows_offset(n, seed, noise, CROSSING_OFFSET_NM)
}

fn crossing_flows_offset(n: usize, seed: u64, noise: Noise, offset_nm: f64) -> ConflictSpec {
    let mut d = Draw {
        rng: ChaCha8Rng::seed_from_u64(seed),
        noise,
    };
    let east = n.div_ceil(2);
    let aircraft = (0..n)
        .map(|k| {
            let (stream, rank) = if k < east { (0, k) } else { (1, k - east) };
            let back = 50.0
                + CROSSING_SPACING_NM * rank as f64
                + if stream == 1 { offset_nm } else { 0.0 };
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

/// The vertical variant of a benchmark (issue 13): its aircraft spread over `levels`
/// adjacent levels 1,000 ft apart around FL350 (aircraft `k` on level `k mod levels`), one in
/// three of them from the second on climbing at 1,500 ft/min to the next level up, and
/// vertical orders allowed (the default band, any 1,000 ft level: the benchmarks' tracks
/// ignore the semicircular rule). Same spec, same seed: the same conflict.
pub fn vertical(mut spec: ConflictSpec, levels: usize) -> ConflictSpec {
    let levels = levels.max(1);
    let base_ft = 35_000.0 - 1000.0 * ((levels - 1) / 2) as f64;
    for (k, a) in spec.aircraft.iter_mut().enumerate() {
        a.altitude_ft = base_ft + 1000.0 * (k % levels) as f64;
        if k % 3 == 1 {
            a.motion.vertical_rate_fpm = Some(1_500.0);
            a.motion.cleared_level_ft = Some(a.altitude_ft + 1000.0);
        }
    }
    spec.levels = Some(crate::model::LevelsSpec {
        semicircular: false,
        ..crate::model::LevelsSpec::default()
    });
    spec
}

/// Radius of the synthetic sector: its airways are chords of this circle.
pub const SECTOR_RADIUS_NM: f64 = 300.0;

/// The sector's airways: bearing of the centre line (degrees) and its offset from the
/// centre (NM, to the right of the bearing). Flown both ways.
const AIRWAYS: [(f64, f64); 12] = [
    (0.0, -200.0),
    (0.0, 120.0),
    (30.0, -60.0),
    (60.0, 180.0),
    (60.0, -150.0),
    (90.0, 40.0),
    (90.0, -240.0),
    (120.0, 100.0),
    (120.0, -120.0),
    (150.0, -20.0),
    (150.0, 220.0),
    (170.0, 160.0),
];

/// Levels by the semicircular rule: eastbound tracks (000-179) on the odd ones, westbound on
/// the even ones, 2000 ft apart within each direction.
const EASTBOUND_FT: [f64; 3] = [31_000.0, 35_000.0, 39_000.0];
const WESTBOUND_FT: [f64; 2] = [33_000.0, 37_000.0];

/// No aircraft starts closer than this to another at its level (none starts in loss).
const SECTOR_MIN_START_SPACING_NM: f64 = 12.0;

/// How far ahead along its airway an aircraft's exit is (its sector boundary), NM.
const SECTOR_MIN_AHEAD_NM: f64 = 40.0;
const SECTOR_MAX_AHEAD_NM: f64 = 100.0;

/// One aircraft in this many climbs or descends to the next level of its direction.
const SECTOR_CHANGING_LEVEL_ONE_IN: usize = 10;

/// A sector's traffic: `n` aircraft on twelve crossing airways over five levels, each on its
/// airway to its exit 40 to 100 NM ahead (where it leaves its sector, or the 600 NM wide
/// region); one in ten climbing
/// or descending 4000 ft at 1500 ft/min; a 40 kt westerly. Starts are drawn uniformly along
/// the airways, at least 12 NM from any other aircraft at the same level. With 200
/// aircraft it holds an hour of a busy sector's traffic at once.
pub fn sector(n: usize, seed: u64, noise: Noise) -> ConflictSpec {
    let mut d = Draw {
        rng: ChaCha8Rng::seed_from_u64(seed),
        noise,
    };
    let mut aircraft: Vec<AircraftSpec> = Vec::with_capacity(n);
    for k in 0..n {
        // Redraw a start too close to another one at its level (a bounded number of times:
        // the last draw is kept, the sector is never that full).
        let mut a = sector_aircraft(&mut d, k);
        for _ in 0..64 {
            let crowded = aircraft.iter().any(|b| {
                (b.altitude_ft - a.altitude_ft).abs() < 1.0
                    && plane_distance_nm(b.position, a.position) < SECTOR_MIN_START_SPACING_NM
            });
            if !crowded {
                break;
            }
            a = sector_aircraft(&mut d, k);
        }
        aircraft.push(a);
    }
    let mut spec = spec(aircraft);
    spec.wind = Some(WindSpecs::Uniform(WindSpec {
        base_ft: None,
        from_deg: 270.0,
        speed_kt: 40.0,
    }));
    spec
}

fn plane_distance_nm(a: Position, b: Position) -> f64 {
    match (a, b) {
        (Position::Plane(p), Position::Plane(q)) => (p - q).norm(),
        _ => f64::INFINITY,
    }
}

/// One aircraft of [`sector`]: an airway, a direction, a level, a start along it.
fn sector_aircraft(d: &mut Draw, k: usize) -> AircraftSpec {
    let (bearing, offset) = AIRWAYS[d.rng.random_range(0..AIRWAYS.len())];
    let backwards = d.rng.random_bool(0.5);
    let heading = if backwards { bearing + 180.0 } else { bearing };
    let u = direction_of_heading(heading).into_inner();
    let right = direction_of_heading(bearing + 90.0).into_inner() * offset;
    let half = (SECTOR_RADIUS_NM * SECTOR_RADIUS_NM - offset * offset).sqrt();
    let along = d.rng.random_range(-half..(half - SECTOR_MIN_AHEAD_NM));
    let ahead = d
        .rng
        .random_range(SECTOR_MIN_AHEAD_NM..SECTOR_MAX_AHEAD_NM)
        .min(half - along);
    let start = PointNm::from(right + u * along);
    let exit = PointNm::from(right + u * (along + ahead));
    let mut a = d.aircraft(format!("SEC{k:03}"), start, exit, 1.0);
    let eastbound = heading.rem_euclid(360.0) < 180.0;
    let levels: &[f64] = if eastbound {
        &EASTBOUND_FT
    } else {
        &WESTBOUND_FT
    };
    let level = d.rng.random_range(0..levels.len());
    a.altitude_ft = levels[level];
    if d.rng.random_range(0..SECTOR_CHANGING_LEVEL_ONE_IN) == 0 {
        let to = if level + 1 < levels.len() {
            level + 1
        } else {
            level - 1
        };
        let up = levels[to] > levels[level];
        a.motion.cleared_level_ft = Some(levels[to]);
        a.motion.vertical_rate_fpm = Some(if up { 1500.0 } else { -1500.0 });
    }
    a
}

/// Distance between two parallel airways of [`airway_grid`], NM.
pub const GRID_SPACING_NM: f64 = 30.0;

/// The five adjacent levels of [`airway_grid`], ft: northbound and eastbound traffic on the
/// odd ones, southbound and westbound on the even ones (the semicircular rule).
const GRID_LEVELS_FT: [f64; 5] = [33_000.0, 34_000.0, 35_000.0, 36_000.0, 37_000.0];

/// Dense traffic: `n` aircraft on a square of side `side_nm` (centred on the origin) crossed
/// by north-south and east-west airways [`GRID_SPACING_NM`] apart, flown both ways, over
/// five adjacent levels by the semicircular rule; each on its airway to its exit 40 to 100 NM
/// ahead (or the square's edge); a 40 kt westerly. Starts are drawn uniformly along the
/// airways, at least 12 NM from any other aircraft at the same level. Its density is
/// `n / side_nm^2` aircraft per NM^2.
pub fn airway_grid(n: usize, side_nm: f64, seed: u64, noise: Noise) -> ConflictSpec {
    let mut d = Draw {
        rng: ChaCha8Rng::seed_from_u64(seed),
        noise,
    };
    let mut aircraft: Vec<AircraftSpec> = Vec::with_capacity(n);
    for k in 0..n {
        // A dense square needs more draws than the sector to find room (none starts in loss).
        let mut a = grid_aircraft(&mut d, k, side_nm);
        for _ in 0..4096 {
            let crowded = aircraft.iter().any(|b| {
                (b.altitude_ft - a.altitude_ft).abs() < 1.0
                    && plane_distance_nm(b.position, a.position) < SECTOR_MIN_START_SPACING_NM
            });
            if !crowded {
                break;
            }
            a = grid_aircraft(&mut d, k, side_nm);
        }
        aircraft.push(a);
    }
    let mut spec = spec(aircraft);
    spec.wind = Some(WindSpecs::Uniform(WindSpec {
        base_ft: None,
        from_deg: 270.0,
        speed_kt: 40.0,
    }));
    spec
}

/// One aircraft of [`airway_grid`]: an airway, a direction, a level, a start along it.
fn grid_aircraft(d: &mut Draw, k: usize, side_nm: f64) -> AircraftSpec {
    let half = side_nm / 2.0;
    let airways = ((side_nm / GRID_SPACING_NM).floor() as usize).max(1);
    let offset = -half + GRID_SPACING_NM * (d.rng.random_range(0..airways) as f64 + 0.5);
    let bearing = if d.rng.random_bool(0.5) { 0.0 } else { 90.0 };
    let backwards = d.rng.random_bool(0.5);
    let heading: f64 = if backwards { bearing + 180.0 } else { bearing };
    let u = direction_of_heading(heading).into_inner();
    let across = direction_of_heading(bearing + 90.0).into_inner() * offset;
    let room = (side_nm - SECTOR_MIN_AHEAD_NM).max(1.0);
    let along = -half + d.rng.random_range(0.0..room);
    let ahead = d
        .rng
        .random_range(SECTOR_MIN_AHEAD_NM..SECTOR_MAX_AHEAD_NM)
        .min(half - along);
    let start = PointNm::from(across + u * along);
    let exit = PointNm::from(across + u * (along + ahead));
    let mut a = d.aircraft(format!("GRD{k:03}"), start, exit, 1.0);
    let eastbound = heading.rem_euclid(360.0) < 180.0;
    let levels: Vec<f64> = GRID_LEVELS_FT
        .iter()
        .copied()
        .filter(|ft| (((ft / 1000.0).round() as i64) % 2 == 1) == eastbound)
        .collect();
    a.altitude_ft = levels[d.rng.random_range(0..levels.len())];
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Conflict, Limits};

    /// Mean legal trajectories per aircraft of `spec`s at `d`.
    fn mean_legal(
        specs: impl Iterator<Item = ConflictSpec>,
        d: crate::trajectory::Discretisation,
    ) -> f64 {
        let (mut legal, mut count) = (0usize, 0usize);
        for spec in specs {
            let c = Conflict::new(
                &spec,
                &Limits {
                    max_aircraft: 32,
                    ..Limits::default()
                },
            )
            .expect("valid");
            for a in &c.aircraft {
                legal +=
                    crate::trajectory::generate(a, &c.zones, &c.wind, &c.execution, &d, &|| false)
                        .set
                        .len();
                count += 1;
            }
        }
        legal as f64 / count as f64
    }

    #[test]
    fn the_paper_profile_gives_the_papers_counts() {
        use crate::trajectory::Discretisation;
        // Table 2 (Crossing Flows, 4 aircraft) and Table 1 (Roundabout, 3 aircraft), the
        // cheap rows; the bench reports all of them.
        let crossing = |d| {
            mean_legal(
                (1..=3).map(|s| crossing_flows_in(Profile::Paper, 4, s, Noise::PAPER)),
                d,
            )
        };
        let roundabout = |d| {
            mean_legal(
                (1..=3).map(|s| roundabout_in(Profile::Paper, 3, s, Noise::PAPER)),
                d,
            )
        };
        for (got, paper) in [
            (crossing(Discretisation::new(2, 2, 3)), 929.0),
            (crossing(Discretisation::new(4, 2, 2)), 1924.0),
            (roundabout(Discretisation::new(4, 2, 2)), 785.47),
            (roundabout(Discretisation::new(4, 3, 2)), 2836.8),
        ] {
            assert!(
                (got / paper - 1.0).abs() < 0.15,
                "{got:.0} against the paper's {paper:.0}"
            );
        }
        // The realistic envelope removes most speed orders: about half the paper's.
        let realistic = mean_legal(
            (1..=3).map(|s| crossing_flows(4, s, Noise::PAPER)),
            Discretisation::new(4, 2, 2),
        );
        assert!(realistic < 0.6 * 1924.0, "{realistic:.0}");
    }

    #[test]
    fn the_papers_streams_meet_at_the_crossing() {
        let start = |c: &ConflictSpec, k: usize| match c.aircraft[k].position {
            Position::Plane(p) => p,
            Position::Geo(_) => unreachable!("the scenarios are in the plane"),
        };
        // Without noise the first aircraft of each stream is as far from the crossing as the
        // other (the east stream's first is aircraft 0, the north stream's aircraft 2 of 4).
        let paper = crossing_flows_in(Profile::Paper, 4, 1, Noise::NONE);
        assert_eq!(start(&paper, 0).x, -50.0);
        assert_eq!(start(&paper, 2).y, -50.0);
        let realistic = crossing_flows_in(Profile::Realistic, 4, 1, Noise::NONE);
        assert_eq!(start(&realistic, 2).y, -50.0 - CROSSING_OFFSET_NM);
        assert_eq!(realistic, crossing_flows(4, 1, Noise::NONE));
        // The paper's aircraft carry their own envelope and a due time; the realistic ones
        // the type table's and the model's default.
        let a = &paper.aircraft[0];
        let p = a.performance.expect("figures");
        assert_eq!(p.max_speed_kt, (1.25 * p.cruise_speed_kt).round());
        let r = roundabout_in(Profile::Paper, 3, 1, Noise::NONE);
        assert!(r.aircraft.iter().all(|a| a.exit_by_s.is_some()));
        assert!(roundabout_in(Profile::Realistic, 3, 1, Noise::NONE)
            .aircraft
            .iter()
            .all(|a| a.exit_by_s.is_none()));
        assert_eq!("paper".parse(), Ok(Profile::Paper));
        assert!("papers".parse::<Profile>().is_err());
    }

    #[test]
    fn generators_are_valid_and_seeded() {
        for n in [2, 3, 4, 6, 8, 10, 20] {
            for seed in 0..5 {
                let limits = Limits {
                    max_aircraft: 32,
                    ..Limits::default()
                };
                Conflict::new(&roundabout(n, seed, Noise::PAPER), &limits).expect("roundabout");
                Conflict::new(&crossing_flows(n, seed, Noise::PAPER), &limits).expect("crossing");
            }
        }
        Conflict::new(&overtake(1, Noise::PAPER), &Limits::default()).expect("overtake");
        let limits = Limits {
            max_aircraft: 200,
            ..Limits::default()
        };
        for seed in 0..3 {
            Conflict::new(&sector(200, seed, Noise::PAPER), &limits).expect("sector");
        }
        assert_eq!(sector(50, 3, Noise::PAPER), sector(50, 3, Noise::PAPER));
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
