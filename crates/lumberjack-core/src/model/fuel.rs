//! The fuel model that costs a trajectory (issue 26): per-type tables generated from OpenAP
//! 2.6.2 by `scripts/fuel-tables.py`, embedded (`fuel_tables.txt`, read at compile time; no
//! I/O at run time), interpolated at the aircraft's mass, true airspeed, pressure altitude
//! and vertical rate. The paper's parabola around one cruise speed
//! ([`super::Performance::fuel_kg_per_nm`]) stays selectable as [`FuelModel::Paper`].
//!
//! # What a table holds, and how a flow is made of it
//! OpenAP's `FuelFlow.enroute(mass, tas, alt, vs)` is a thrust ratio (the clean drag of its
//! drag polar plus the weight's share, `mass g sin(gamma)`, per engine over the engine's
//! maximum thrust) put through a limiter and a fuel curve. The table holds the drag's share
//! on a grid (mass x vertical rate x altitude x TAS: smooth, so multilinear interpolation is
//! within 0.6 % of OpenAP, `scripts/fuel-tables.py --check`); [`TableFuel::flow_kg_s`] adds
//! the weight's share exactly and applies OpenAP's own limiter and curve ([`Curve`]). Mass is
//! interpolated in its square (the induced drag goes with it). Turboprops, which OpenAP does
//! not have, are the same physics with a shaft-power ratio and a power-specific fuel
//! consumption, from published figures (estimates; their notes say so).
//!
//! # Wind and what is not in the table
//! The table is flow over the air. The wind enters through time: a trajectory's fuel is the
//! flow integrated over the time it takes, so fuel per NM over the ground is flow over ground
//! speed. Nothing is adjusted by hand: no optimum level, no mirrored curve.
//!
//! # Leaving below the aircraft's own level
//! An aircraft that leaves the sector below its own profile's level still has to climb back
//! to it: [`TableFuel::climb_back_kg`] charges the table's price of that climb (at the type's
//! climb rate), so that a descent is not priced as free fuel that the next sector pays back.
//! Leaving above is priced as OpenAP prices the plan: the climb's fuel is spent, no credit.
//!
//! This module is data and arithmetic only.

use std::sync::{Arc, OnceLock};

/// The tables as generated (`scripts/fuel-tables.py`).
const TABLES_TXT: &str = include_str!("fuel_tables.txt");

/// Which fuel model costs the trajectories: the service's default, or the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FuelModel {
    /// Per-type tables from OpenAP 2.6.2 (turboprops: published estimates).
    #[default]
    Tables,
    /// The paper's parabola around one cruise speed per type, with level changes costed by
    /// [`super::performance::VerticalPerformance`] (`--profile paper`).
    Paper,
}

impl FuelModel {
    pub const ALL: [FuelModel; 2] = [FuelModel::Tables, FuelModel::Paper];

    /// The name on the wire and the command line.
    pub fn name(self) -> &'static str {
        match self {
            FuelModel::Tables => "tables",
            FuelModel::Paper => "paper",
        }
    }
}

impl std::str::FromStr for FuelModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        FuelModel::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown fuel model '{s}': expected tables or paper"))
    }
}

/// How a type is powered (ICAO Doc 8643's engine type): a type without a row of its own flies
/// as a row of its own class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EngineClass {
    Jet,
    Turboprop,
    Piston,
}

/// The fuel curve of a thrust (power) ratio `r`, kg/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curve {
    /// OpenAP's `FuelFlow.at_thrust`: `engines scale (c1 - exp(-c2 (x e^(c3 x) - ln(c1) / c2)))`
    /// with `x` the ratio through its smooth limiter to [0.03, 1.2].
    OpenAp {
        c1: f64,
        c2: f64,
        c3: f64,
        scale: f64,
        engines: f64,
    },
    /// A turboprop: the flow at rated power times the power ratio, never below idle.
    Power {
        rated_flow_kg_s: f64,
        idle_ratio: f64,
    },
}

/// `ln(1 + e^x)` without overflow; `x` itself from 36 up and 0 from -745 down, where that is
/// exact to rounding.
fn softplus(x: f64) -> f64 {
    if x > 36.0 {
        x
    } else {
        x.exp().ln_1p()
    }
}

/// `softplus(50)`, the limiter's scale.
const SOFTPLUS_50: f64 = 50.0;

impl Curve {
    pub fn flow_kg_s(&self, ratio: f64) -> f64 {
        match *self {
            Curve::OpenAp {
                c1,
                c2,
                c3,
                scale,
                engines,
            } => {
                // OpenAP's limiter (`FuelFlow.at_thrust`).
                let x = (softplus(50.0 * (ratio - 0.03)) - softplus(45.0 * (ratio - 1.2)))
                    / SOFTPLUS_50
                    + 0.03;
                // c1 - exp(-c2 (x e^(c3 x) - ln(c1) / c2)) = c1 (1 - exp(-c2 x e^(c3 x))).
                engines * scale * c1 * (1.0 - (-c2 * x * (c3 * x).exp()).exp())
            }
            Curve::Power {
                rated_flow_kg_s,
                idle_ratio,
            } => rated_flow_kg_s * ratio.max(idle_ratio),
        }
    }
}

/// The weight's share of the ratio, per kg of mass and unit `sin(gamma)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Climb {
    /// Of a thrust ratio (jets).
    Thrust(f64),
    /// Of a power ratio, also per m/s of TAS (turboprops).
    Power(f64),
}

/// m/s per kt and per ft/min, as OpenAP's `aero` has them.
const MPS_PER_KT: f64 = 0.514444;
const MPS_PER_FPM: f64 = 0.00508;

impl Climb {
    fn share(&self, mass_kg: f64, tas_kt: f64, vs_fpm: f64) -> f64 {
        if vs_fpm == 0.0 {
            return 0.0;
        }
        let (v_mps, w_mps) = (tas_kt * MPS_PER_KT, vs_fpm * MPS_PER_FPM);
        let sin_gamma = w_mps / v_mps.hypot(w_mps);
        match *self {
            Climb::Thrust(k) => k * mass_kg * sin_gamma,
            Climb::Power(k) => k * mass_kg * sin_gamma * v_mps,
        }
    }
}

/// One type's table, as generated.
#[derive(Debug, Clone, PartialEq)]
pub struct FuelTable {
    /// The row of [`super::performance::TYPES`] it belongs to.
    pub row: String,
    pub engine_class: EngineClass,
    pub oew_kg: f64,
    pub mtow_kg: f64,
    /// Where the numbers come from (OpenAP's function and type, or the estimate's figures).
    pub note: String,
    pub curve: Curve,
    pub climb: Climb,
    /// Grid masses: light (OEW), reference, heavy (MTOW).
    pub mass_kg: Vec<f64>,
    pub vs_fpm: Vec<f64>,
    pub alt_ft: Vec<f64>,
    pub tas_kt: Vec<f64>,
    /// The drag's share of the ratio, `[mass][vs][alt][tas]`.
    pub ratio: Vec<f64>,
}

/// The embedded tables, parsed once; empty if they do not parse (a build defect that
/// `the_embedded_tables_parse` catches: every aircraft then flies the paper's model).
pub fn tables() -> &'static [FuelTable] {
    static TABLES: OnceLock<Vec<FuelTable>> = OnceLock::new();
    TABLES.get_or_init(|| parse(TABLES_TXT).unwrap_or_default())
}

/// The table of a row of [`super::performance::TYPES`].
pub fn table(row: &str) -> Option<&'static FuelTable> {
    tables().iter().find(|t| t.row.eq_ignore_ascii_case(row))
}

fn numbers(words: &[&str]) -> Result<Vec<f64>, String> {
    words
        .iter()
        .map(|w| w.parse::<f64>().map_err(|e| format!("{w}: {e}")))
        .collect()
}

/// Parses the generated text (its header says the format).
pub fn parse(text: &str) -> Result<Vec<FuelTable>, String> {
    let mut out: Vec<FuelTable> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let words: Vec<&str> = line.split_whitespace().collect();
        let Some((&key, rest)) = words.split_first() else {
            continue;
        };
        if key.starts_with('#') {
            continue;
        }
        let at = |e: String| format!("line {}: {e}", n + 1);
        if key == "table" {
            out.push(new_table(rest).map_err(at)?);
            continue;
        }
        let t = out.last_mut().ok_or_else(|| at("no table yet".into()))?;
        match key {
            "note" => t.note = rest.join(" "),
            "curve" => t.curve = curve(rest).map_err(at)?,
            "climb" => t.climb = climb(rest).map_err(at)?,
            "mass_kg" => t.mass_kg = numbers(rest).map_err(at)?,
            "vs_fpm" => t.vs_fpm = numbers(rest).map_err(at)?,
            "alt_ft" => t.alt_ft = numbers(rest).map_err(at)?,
            "tas_kt" => t.tas_kt = numbers(rest).map_err(at)?,
            "ratio" => t.ratio.extend(numbers(rest).map_err(at)?),
            other => return Err(at(format!("unknown line '{other}'"))),
        }
    }
    for t in &out {
        check(t)?;
    }
    Ok(out)
}

fn new_table(rest: &[&str]) -> Result<FuelTable, String> {
    let [row, class, oew, mtow] = rest else {
        return Err("table: ROW CLASS OEW_KG MTOW_KG".into());
    };
    let engine_class = match *class {
        "jet" => EngineClass::Jet,
        "turboprop" => EngineClass::Turboprop,
        "piston" => EngineClass::Piston,
        other => return Err(format!("unknown engine class {other}")),
    };
    let [oew_kg, mtow_kg] = numbers(&[oew, mtow])?[..] else {
        return Err("table: two masses".into());
    };
    Ok(FuelTable {
        row: row.to_string(),
        engine_class,
        oew_kg,
        mtow_kg,
        note: String::new(),
        curve: Curve::Power {
            rated_flow_kg_s: 0.0,
            idle_ratio: 0.0,
        },
        climb: Climb::Thrust(0.0),
        mass_kg: Vec::new(),
        vs_fpm: Vec::new(),
        alt_ft: Vec::new(),
        tas_kt: Vec::new(),
        ratio: Vec::new(),
    })
}

fn curve(rest: &[&str]) -> Result<Curve, String> {
    match rest.split_first() {
        Some((&"openap", v)) => match numbers(v)?[..] {
            [c1, c2, c3, scale, engines] => Ok(Curve::OpenAp {
                c1,
                c2,
                c3,
                scale,
                engines,
            }),
            _ => Err("curve openap: c1 c2 c3 scale engines".into()),
        },
        Some((&"power", v)) => match numbers(v)?[..] {
            [rated_flow_kg_s, idle_ratio] => Ok(Curve::Power {
                rated_flow_kg_s,
                idle_ratio,
            }),
            _ => Err("curve power: rated flow, idle ratio".into()),
        },
        _ => Err("curve: openap or power".into()),
    }
}

fn climb(rest: &[&str]) -> Result<Climb, String> {
    match rest {
        ["thrust", k] => Ok(Climb::Thrust(numbers(&[k])?[0])),
        ["power", k] => Ok(Climb::Power(numbers(&[k])?[0])),
        _ => Err("climb: thrust K or power K".into()),
    }
}

fn check(t: &FuelTable) -> Result<(), String> {
    let axes = [&t.mass_kg, &t.vs_fpm, &t.alt_ft, &t.tas_kt];
    for ax in axes {
        if ax.len() < 2 || ax.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!("{}: an axis is not increasing", t.row));
        }
    }
    if ![&t.vs_fpm, &t.alt_ft, &t.tas_kt]
        .iter()
        .all(|a| is_uniform(a))
    {
        return Err(format!(
            "{}: vs, alt and tas axes must be evenly spaced",
            t.row
        ));
    }
    let n: usize = axes.iter().map(|a| a.len()).product();
    if t.ratio.len() != n || t.ratio.iter().any(|r| !r.is_finite()) {
        return Err(format!("{}: {} ratios, {n} expected", t.row, t.ratio.len()));
    }
    if !(t.oew_kg > 0.0 && t.oew_kg < t.mtow_kg) {
        return Err(format!("{}: OEW and MTOW", t.row));
    }
    Ok(())
}

/// Where `x` lies on `axis`: the cell's lower index and the weight of the upper node, clamped
/// to the axis (the edge's value outside it).
fn locate(axis: &[f64], x: f64) -> (usize, f64) {
    let last = axis.len() - 2;
    let x = x.clamp(axis[0], axis[last + 1]);
    let i = axis
        .partition_point(|&a| a <= x)
        .saturating_sub(1)
        .min(last);
    (i, (x - axis[i]) / (axis[i + 1] - axis[i]))
}

/// An evenly spaced axis, located by arithmetic (the generated vertical-rate, altitude and
/// TAS axes are: `check` makes sure).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Uniform {
    first: f64,
    step: f64,
    cells: usize,
}

impl Uniform {
    fn of(axis: &[f64]) -> Self {
        Self {
            first: axis[0],
            step: axis[1] - axis[0],
            cells: axis.len() - 1,
        }
    }

    fn locate(&self, x: f64) -> (usize, f64) {
        let u = ((x - self.first) / self.step).clamp(0.0, self.cells as f64);
        // `u` is within [0, cells] (NaN only from a NaN input): the cast cannot wrap.
        let i = (u as usize).min(self.cells - 1);
        (i, u - i as f64)
    }
}

fn is_uniform(axis: &[f64]) -> bool {
    let step = axis[1] - axis[0];
    axis.windows(2)
        .all(|w| ((w[1] - w[0]) - step).abs() <= 1e-9 * step.abs().max(1.0))
}

impl FuelTable {
    /// The documented reference mass: halfway from OEW to MTOW.
    pub fn reference_mass_kg(&self) -> f64 {
        0.5 * (self.oew_kg + self.mtow_kg)
    }

    /// The table at one mass: what an aircraft's trajectories are costed with.
    pub fn at_mass(&'static self, mass_kg: f64) -> TableFuel {
        let sq: Vec<f64> = self.mass_kg.iter().map(|m| m * m).collect();
        let (i, w) = locate(&sq, mass_kg * mass_kg);
        let slice = self.vs_fpm.len() * self.alt_ft.len() * self.tas_kt.len();
        let lo = &self.ratio[i * slice..(i + 1) * slice];
        let hi = &self.ratio[(i + 1) * slice..(i + 2) * slice];
        TableFuel {
            table: self,
            mass_kg,
            axes: [
                Uniform::of(&self.vs_fpm),
                Uniform::of(&self.alt_ft),
                Uniform::of(&self.tas_kt),
            ],
            ratio: lo.iter().zip(hi).map(|(a, b)| a + w * (b - a)).collect(),
        }
    }
}

/// One type's table at one aircraft's mass.
#[derive(Debug, Clone, PartialEq)]
pub struct TableFuel {
    pub table: &'static FuelTable,
    pub mass_kg: f64,
    /// The vertical-rate, altitude and TAS axes.
    axes: [Uniform; 3],
    /// The drag's share at this mass, `[vs][alt][tas]`.
    ratio: Vec<f64>,
}

/// Gauss-Legendre nodes on [-1, 1] and weights, three points (exact to degree five).
const GAUSS3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// Two points (exact to degree three): enough on a piece no longer than a grid cell.
const GAUSS2: [(f64, f64); 2] = [
    (-0.577_350_269_189_625_8, 1.0),
    (0.577_350_269_189_625_8, 1.0),
];

/// Most sub-intervals of one leg's integral.
const MAX_PIECES: usize = 16;

impl TableFuel {
    /// Fuel flow, kg/s, at `tas_kt`, `alt_ft` and vertical rate `vs_fpm`.
    pub fn flow_kg_s(&self, tas_kt: f64, alt_ft: f64, vs_fpm: f64) -> f64 {
        let t = self.table;
        let (vi, vw) = self.axes[0].locate(vs_fpm);
        let (ai, aw) = self.axes[1].locate(alt_ft);
        let (ti, tw) = self.axes[2].locate(tas_kt);
        let (na, nt) = (self.axes[1].cells + 1, self.axes[2].cells + 1);
        let mut drag = 0.0;
        for (dv, wv) in [(0, 1.0 - vw), (1, vw)] {
            for (da, wa) in [(0, 1.0 - aw), (1, aw)] {
                let base = ((vi + dv) * na + ai + da) * nt + ti;
                let along = self.ratio[base] + tw * (self.ratio[base + 1] - self.ratio[base]);
                drag += wv * wa * along;
            }
        }
        t.curve
            .flow_kg_s(drag + t.climb.share(self.mass_kg, tas_kt, vs_fpm))
    }

    /// Fuel burned over `duration_s` while the speed goes linearly from `v0_kt` to `v1_kt`
    /// and the altitude from `alt0_ft` at `rate_fpm`. A leg at one speed and level is one
    /// flow times its duration; otherwise two-point Gauss-Legendre on pieces no longer than
    /// the grid's cells (TAS and altitude), so that the interpolated flow is smooth on nearly
    /// all of each.
    pub fn fuel_kg(
        &self,
        (v0_kt, v1_kt): (f64, f64),
        alt0_ft: f64,
        rate_fpm: f64,
        duration_s: f64,
    ) -> f64 {
        if duration_s <= 0.0 {
            return 0.0;
        }
        let dalt_ft = rate_fpm * duration_s / 60.0;
        if v0_kt == v1_kt && rate_fpm == 0.0 {
            return self.flow_kg_s(v0_kt, alt0_ft, 0.0) * duration_s;
        }
        let cells = (v1_kt - v0_kt).abs() / self.axes[2].step + dalt_ft.abs() / self.axes[1].step;
        // Finite and non-negative (the legs are): the cast cannot wrap.
        let pieces = (cells.ceil() as usize).clamp(1, MAX_PIECES);
        let h = duration_s / pieces as f64;
        let mut fuel = 0.0;
        for k in 0..pieces {
            for (x, w) in GAUSS2 {
                let f = (k as f64 + 0.5 * (1.0 + x)) / pieces as f64;
                let v = v0_kt + (v1_kt - v0_kt) * f;
                fuel += 0.5 * h * w * self.flow_kg_s(v, alt0_ft + dalt_ft * f, rate_fpm);
            }
        }
        fuel
    }

    /// The fuel of a climb from `from_ft` up to `to_ft` at `rate_fpm` and `speed_kt`, over
    /// level flight's at the same levels (the module doc); zero from above.
    pub fn climb_back_kg(&self, speed_kt: f64, from_ft: f64, to_ft: f64, rate_fpm: f64) -> f64 {
        let dh_ft = to_ft - from_ft;
        if dh_ft <= 0.0 || rate_fpm <= 0.0 {
            return 0.0;
        }
        let duration_s = 60.0 * dh_ft / rate_fpm;
        let climb = self.fuel_kg((speed_kt, speed_kt), from_ft, rate_fpm, duration_s);
        let level = self.level_kg(speed_kt, from_ft, to_ft, duration_s);
        climb - level
    }

    /// Level flight at `speed_kt` for `duration_s`, averaged over the levels from `lo_ft` to
    /// `hi_ft` (the ones a climb between them passes).
    fn level_kg(&self, speed_kt: f64, lo_ft: f64, hi_ft: f64, duration_s: f64) -> f64 {
        GAUSS3
            .iter()
            .map(|&(x, w)| {
                let alt = lo_ft + (hi_ft - lo_ft) * 0.5 * (1.0 + x);
                0.5 * w * self.flow_kg_s(speed_kt, alt, 0.0)
            })
            .sum::<f64>()
            * duration_s
    }
}

/// How an aircraft's fuel is costed.
#[derive(Debug, Clone, PartialEq)]
pub enum AircraftFuel {
    /// The paper's model ([`FuelModel::Paper`], or figures given in the request).
    Paper,
    /// Its type's table at its mass.
    Table(Arc<TableFuel>),
}

#[cfg(test)]
mod tests {
    use super::*;

    const REFERENCE_TXT: &str = include_str!("fuel_reference.txt");

    #[test]
    fn the_embedded_tables_parse() {
        let parsed = parse(TABLES_TXT).expect("the generated tables parse");
        assert_eq!(parsed.len(), tables().len());
        assert!(parsed.len() >= 29);
        for t in tables() {
            assert!(!t.note.is_empty(), "{}", t.row);
            assert_eq!(t.mass_kg.len(), 3, "{}", t.row);
            assert!(
                (t.mass_kg[1] - t.reference_mass_kg()).abs() < 1.0,
                "{}",
                t.row
            );
        }
    }

    /// Every flow the script took straight from OpenAP (grid and off-grid points over each
    /// type's envelope: any mass from OEW to MTOW, 0.8 to 1.07 of cruise speed, FL200 to the
    /// ceiling, level and up to 3,000 ft/min either way) is within 2 % of the table's.
    #[test]
    fn the_tables_agree_with_openap_within_2_percent() {
        let mut worst = (0.0, String::new());
        let mut n = 0;
        for line in REFERENCE_TXT.lines().filter(|l| !l.starts_with('#')) {
            let w: Vec<&str> = line.split_whitespace().collect();
            let v = numbers(&w[1..]).expect("numbers");
            let [mass, tas, alt, vs, want] = v[..] else {
                panic!("{line}");
            };
            let t = table(w[0]).expect("a table for every reference row");
            let got = t.at_mass(mass).flow_kg_s(tas, alt, vs);
            let err = (got - want).abs() / want;
            assert!(err < 0.02, "{line}: {got}");
            if err > worst.0 {
                worst = (err, line.to_string());
            }
            n += 1;
        }
        assert!(n > 1000, "{n} reference points");
        assert!(worst.0 < 0.01, "worst {worst:?}");
    }

    /// The figures: OpenAP, A320 at FL380, (OEW + MTOW) / 2: 6.00 kg/NM at 400 kt,
    /// 5.74 at 420, 5.55 at 440, 5.48 at 450, 5.42 at 460, 5.37 at 470: slower costs more.
    #[test]
    fn slower_at_cruise_costs_more_per_nm_as_openap_says() {
        let t = table("A320").expect("A320");
        let a320 = t.at_mass(t.reference_mass_kg());
        let per_nm = |v: f64| a320.flow_kg_s(v, 38_000.0, 0.0) * 3600.0 / v;
        for (v, want) in [
            (400.0, 6.00),
            (420.0, 5.74),
            (440.0, 5.55),
            (450.0, 5.48),
            (460.0, 5.42),
            (470.0, 5.37),
        ] {
            assert!((per_nm(v) - want).abs() < 0.03, "{v} kt: {}", per_nm(v));
        }
        assert!(per_nm(419.0) > per_nm(450.0));
    }

    #[test]
    fn the_integral_matches_fine_quadrature() {
        let t = table("B738").expect("B738");
        let b738 = t.at_mass(70_000.0);
        let (v0, v1, d, alt0, rate) = (450.0, 420.0, 120.0, 35_000.0, -1_500.0);
        let n = 20_000;
        let fine: f64 = (0..n)
            .map(|i| {
                let f = (i as f64 + 0.5) / n as f64;
                b738.flow_kg_s(v0 + (v1 - v0) * f, alt0 + rate * d / 60.0 * f, rate) * d / n as f64
            })
            .sum();
        let got = b738.fuel_kg((v0, v1), alt0, rate, d);
        assert!((got - fine).abs() / fine < 1e-3, "{got} vs {fine}");
        let level = b738.fuel_kg((450.0, 450.0), 35_000.0, 0.0, 60.0);
        assert_eq!(level, 60.0 * b738.flow_kg_s(450.0, 35_000.0, 0.0));
    }

    /// A climb costs fuel over level flight; the way back up from below is charged, from above
    /// nothing; a heavier aircraft burns more.
    #[test]
    fn climbs_cost_and_mass_counts() {
        let t = table("A321").expect("A321");
        let a321 = t.at_mass(t.reference_mass_kg());
        assert!(a321.flow_kg_s(450.0, 35_000.0, 1_000.0) > a321.flow_kg_s(450.0, 35_000.0, 0.0));
        assert!(a321.flow_kg_s(450.0, 35_000.0, -1_000.0) < a321.flow_kg_s(450.0, 35_000.0, 0.0));
        assert!(a321.climb_back_kg(450.0, 34_000.0, 35_000.0, 1_000.0) > 5.0);
        assert_eq!(a321.climb_back_kg(450.0, 36_000.0, 35_000.0, 1_000.0), 0.0);
        let heavy = t.at_mass(t.mtow_kg).flow_kg_s(450.0, 35_000.0, 0.0);
        let light = t.at_mass(t.oew_kg).flow_kg_s(450.0, 35_000.0, 0.0);
        assert!(heavy > a321.flow_kg_s(450.0, 35_000.0, 0.0) && light < heavy);
    }
}
