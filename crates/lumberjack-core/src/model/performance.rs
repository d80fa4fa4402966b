//! Aircraft performance: speed envelope, acceleration, and the fuel model that costs a
//! trajectory.
//!
//! # Fuel model
//! Fuel burned per nautical mile at true airspeed `v` is
//! `f(v) = f_c * (1 + K * (v / v_c - 1)^2)`, where `v_c` is the type's normal cruise speed and
//! `f_c = ff_c * 3600 / v_c` the fuel per NM there. The fuel flow is `ff(v) = f(v) * v / 3600`
//! (kg/s). So `f` is lowest at `v_c`: a detour costs its extra distance, and both speeding up
//! and slowing down cost extra fuel per NM (with `K = 2`, a 10 % speed change costs 2 % more
//! fuel per NM). During a speed change the speed is linear in time, so `ff` is a cubic in
//! time and Simpson's rule integrates it exactly.
//!
//! # Sources and calibration
//! `ff_c` and `v_c` are level cruise at FL350, mid mass, from OpenAP (Sun, Hoekstra, Ellerbroek,
//! "OpenAP: An open-source aircraft performance model for air transportation studies and
//! simulations", Aerospace 2020) as quoted in the project's issue: A320 0.71 kg/s at 450 kt,
//! B738 0.69 at 450, E190 0.53 at 444, A333 1.53 at 467, B789 1.92 at 490, B77W 3.04 at 484,
//! A388 3.70 at 484, C550 0.20 at 386. The other types are scaled from those neighbours by
//! published mass and engine data and are marked as estimates below. Accelerations at altitude
//! are 0.5 to 0.8 kt/s, slower for heavies.
//!
//! # Speed envelope at the aircraft's level
//! The fastest speed ordered is the slower of a Mach and a CAS limit, converted to a true
//! airspeed at the aircraft's level in the standard atmosphere ([`super::isa`]). Where OpenAP
//! has the type, they are its WRAP cruise maxima (`cr_v_mach_max`, and the CAS maximum of its
//! cruise envelope), the envelope BlueSky flies the type with: A320 0.80 / 317 kt, B738
//! 0.80 / 313, B77W 0.86 / 330, A333 0.83 / 321, E190 0.79 / 309 (their families alike).
//! Elsewhere they are the type certificate's MMO and VMO (EASA/FAA TCDS) less the margin that
//! OpenAP's figures keep below them for those types (0.02 Mach, 20-30 kt): A350 and A380 0.89 /
//! 340 kt, B747-400 0.92 / 365, B747-8 0.90 / 365, B777-200 0.87 / 330, B787 0.90 / 360, A220
//! 0.82 / 330, CRJ900 0.85 / 335, Citation II 0.705 / 262, ATR 72 250 kt (no Mach limit of its
//! own: 0.60 stands in, never the binding one). The slowest speed ordered stays `0.80 v_c`,
//! the buffet margin at cruise level.
//!
//! # Any designator: type, family, fallback
//! [`resolve`] never fails. A designator in [`TYPES`] uses its own row (`Type`); a variant in
//! [`FAMILIES`] uses its family's row (`Family`: a B39M flies as the B739, an E75L as the
//! E170, a BCS1 as the BCS3); anything else falls back by wake
//! category (`Fallback`): the category of the designators in [`WAKE_CATEGORIES`], else
//! medium, the most common en-route category. Each category flies as one calibrated row:
//! light as the C550, medium as the A320, heavy as the A333, super as the A388. `ZZZZ` ("type
//! not designated") is such a fallback. The source is reported with every advisory, so that
//! a guessed model is never silent.
//!
//! # The envelope limits the orders, never the state
//! The table's envelope bounds the speeds the service may *order*. An aircraft reported
//! outside it (a tailwind, an old table, a fast pilot) is flying that speed, so
//! [`Performance::widened_to`] stretches the envelope to include it: the do-nothing trajectory
//! stays legal, speed reductions from it are offered, and no speed-up is ever ordered above
//! `max(current, table max)`.
//!
//! This module is data and arithmetic only.

/// The fastest true airspeed accepted, as a state or as a model's top speed. The fastest
/// subsonic jets (Citation X, G650, B747 at MMO 0.92-0.935) fly about 540 kt TAS at
/// altitude; 700 kt leaves a margin above them and still catches the commonest mistake, a
/// speed in km/h (491 kt is 909 km/h).
pub const MAX_TAS_KT: f64 = 700.0;

/// The slowest speed a model's envelope may reach: the slowest powered aircraft (microlights,
/// airships) fly about 20 kt. Below it the figures are not an aircraft's, and the fuel model
/// (quadratic in speed over cruise speed) would overflow for a state far above them.
pub const MIN_MODEL_SPEED_KT: f64 = 20.0;

/// Curvature of the fuel-per-NM penalty around the cruise speed.
pub const FUEL_SPEED_PENALTY: f64 = 2.0;

/// Performance of one aircraft, at its cruise level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Performance {
    pub min_speed_kt: f64,
    pub max_speed_kt: f64,
    pub cruise_speed_kt: f64,
    /// Acceleration in level flight, kt per second.
    pub accel_kt_per_s: f64,
    /// Deceleration in level flight, kt per second (positive).
    pub decel_kt_per_s: f64,
    /// Fuel flow at the cruise speed, kg per second.
    pub cruise_fuel_kg_per_s: f64,
}

impl Performance {
    /// Fuel burned per NM at `speed_kt`.
    pub fn fuel_kg_per_nm(&self, speed_kt: f64) -> f64 {
        let f_c = self.cruise_fuel_kg_per_s * 3600.0 / self.cruise_speed_kt;
        let r = speed_kt / self.cruise_speed_kt - 1.0;
        f_c * (1.0 + FUEL_SPEED_PENALTY * r * r)
    }

    /// Fuel flow at `speed_kt`, kg per second.
    pub fn fuel_flow_kg_per_s(&self, speed_kt: f64) -> f64 {
        self.fuel_kg_per_nm(speed_kt) * speed_kt / 3600.0
    }

    /// Fuel burned over `duration_s` while the speed goes linearly from `v0_kt` to `v1_kt`.
    pub fn fuel_kg_linear(&self, v0_kt: f64, v1_kt: f64, duration_s: f64) -> f64 {
        // The flow is cubic in time here, so Simpson's rule is exact.
        let mid = self.fuel_flow_kg_per_s(0.5 * (v0_kt + v1_kt));
        duration_s / 6.0
            * (self.fuel_flow_kg_per_s(v0_kt) + 4.0 * mid + self.fuel_flow_kg_per_s(v1_kt))
    }

    /// The envelope stretched to include `speed_kt`, a speed the aircraft is flying or was
    /// asked to reach: the state given is admissible by definition.
    pub fn widened_to(self, speed_kt: f64) -> Self {
        Self {
            min_speed_kt: self.min_speed_kt.min(speed_kt),
            max_speed_kt: self.max_speed_kt.max(speed_kt),
            ..self
        }
    }

    /// Checks that the figures make physical sense; returns the name of the bad field.
    pub fn invalid_field(&self) -> Option<(&'static str, &'static str)> {
        let fields = [
            ("min_speed_kt", self.min_speed_kt),
            ("max_speed_kt", self.max_speed_kt),
            ("cruise_speed_kt", self.cruise_speed_kt),
            ("accel_kt_per_s", self.accel_kt_per_s),
            ("decel_kt_per_s", self.decel_kt_per_s),
            ("cruise_fuel_kg_per_s", self.cruise_fuel_kg_per_s),
        ];
        for (name, v) in fields {
            if !v.is_finite() {
                return Some((name, "must be a finite number"));
            }
            if v <= 0.0 {
                return Some((name, "must be positive"));
            }
        }
        if self.min_speed_kt < MIN_MODEL_SPEED_KT {
            return Some(("min_speed_kt", "must be at least 20 kt"));
        }
        if self.min_speed_kt >= self.max_speed_kt {
            return Some(("min_speed_kt", "must be below max_speed_kt"));
        }
        if self.max_speed_kt > MAX_TAS_KT {
            return Some(("max_speed_kt", "must be at most 700 kt"));
        }
        if self.accel_kt_per_s > 20.0 {
            return Some(("accel_kt_per_s", "must be at most 20 kt/s"));
        }
        if self.decel_kt_per_s > 20.0 {
            return Some(("decel_kt_per_s", "must be at most 20 kt/s"));
        }
        if self.cruise_speed_kt < self.min_speed_kt || self.cruise_speed_kt > self.max_speed_kt {
            return Some((
                "cruise_speed_kt",
                "must lie within [min_speed_kt, max_speed_kt]",
            ));
        }
        None
    }
}

/// One row of the type table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TypeRecord {
    pub icao: &'static str,
    pub cruise_speed_kt: f64,
    pub cruise_fuel_kg_per_s: f64,
    pub accel_kt_per_s: f64,
    pub decel_kt_per_s: f64,
    /// The fastest Mach number ordered (see the module doc).
    pub max_mach: f64,
    /// The fastest calibrated airspeed ordered, kt.
    pub max_cas_kt: f64,
    /// True when the fuel figure is OpenAP's, false when scaled from a neighbour.
    pub openap_calibrated: bool,
}

/// The level of the table's cruise figures.
pub const REFERENCE_LEVEL_FT: f64 = 35_000.0;

/// Margin kept below the certified MMO where OpenAP has no cruise maximum for the type.
pub const MMO_MARGIN: f64 = 0.02;
/// Margin kept below the certified VMO there, kt CAS.
pub const VMO_MARGIN_KT: f64 = 25.0;

impl TypeRecord {
    /// The fastest true airspeed that may be ordered at `alt_ft`.
    pub fn max_speed_at_kt(&self, alt_ft: f64) -> f64 {
        let by_mach = super::isa::tas_of_mach_kt(self.max_mach, alt_ft);
        let by_cas = super::isa::tas_of_cas_kt(self.max_cas_kt, alt_ft);
        by_mach.min(by_cas).floor()
    }

    /// The model at the table's reference level (FL350, where the cruise figures are).
    pub fn performance(&self) -> Performance {
        self.performance_at(REFERENCE_LEVEL_FT)
    }

    /// The model at `alt_ft`: the speed envelope of that level.
    pub fn performance_at(&self, alt_ft: f64) -> Performance {
        let min_speed_kt = (0.80 * self.cruise_speed_kt).round();
        Performance {
            min_speed_kt,
            // A level where the limits fall below the buffet margin leaves no speed order.
            max_speed_kt: self.max_speed_at_kt(alt_ft).max(min_speed_kt),
            cruise_speed_kt: self.cruise_speed_kt,
            accel_kt_per_s: self.accel_kt_per_s,
            decel_kt_per_s: self.decel_kt_per_s,
            cruise_fuel_kg_per_s: self.cruise_fuel_kg_per_s,
        }
    }
}

/// A row: designator, cruise TAS, fuel flow there, acceleration and deceleration, the speed
/// limits `(max Mach, max CAS)`, and whether the fuel figure is OpenAP's. Limits given as
/// `Certified(mmo, vmo)` keep [`MMO_MARGIN`] and [`VMO_MARGIN_KT`] below them.
const fn rec(
    icao: &'static str,
    v: f64,
    ff: f64,
    (acc, dec): (f64, f64),
    limits: Limits,
    openap: bool,
) -> TypeRecord {
    let (max_mach, max_cas_kt) = match limits {
        Limits::Wrap(m, cas) => (m, cas),
        Limits::Certified(mmo, vmo) => (mmo - MMO_MARGIN, vmo - VMO_MARGIN_KT),
    };
    TypeRecord {
        icao,
        cruise_speed_kt: v,
        cruise_fuel_kg_per_s: ff,
        accel_kt_per_s: acc,
        decel_kt_per_s: dec,
        max_mach,
        max_cas_kt,
        openap_calibrated: openap,
    }
}

/// Where a row's speed limits come from.
enum Limits {
    /// OpenAP WRAP's cruise maxima: Mach, CAS (kt).
    Wrap(f64, f64),
    /// The type certificate's MMO and VMO (kt CAS).
    Certified(f64, f64),
}
use Limits::{Certified, Wrap};

/// The type table, in ICAO designator order.
pub const TYPES: &[TypeRecord] = &[
    rec("A19N", 450.0, 0.56, (0.7, 0.9), Wrap(0.8, 317.0), false),
    rec("A20N", 450.0, 0.60, (0.7, 0.9), Wrap(0.8, 317.0), false),
    rec("A21N", 450.0, 0.70, (0.6, 0.8), Wrap(0.8, 317.0), false),
    rec("A319", 447.0, 0.66, (0.7, 0.9), Wrap(0.8, 317.0), false),
    rec("A320", 450.0, 0.71, (0.7, 0.9), Wrap(0.8, 317.0), true),
    rec("A321", 450.0, 0.83, (0.6, 0.8), Wrap(0.8, 317.0), false),
    rec("A332", 470.0, 1.45, (0.5, 0.7), Wrap(0.83, 321.0), false),
    rec("A333", 467.0, 1.53, (0.5, 0.7), Wrap(0.83, 321.0), true),
    rec(
        "A359",
        488.0,
        1.58,
        (0.5, 0.7),
        Certified(0.89, 340.0),
        false,
    ),
    rec(
        "A388",
        484.0,
        3.70,
        (0.4, 0.6),
        Certified(0.89, 340.0),
        true,
    ),
    // Estimate: ATR 72-600 at FL250, about 700 kg/h at 275 kt TAS.
    rec(
        "AT76",
        275.0,
        0.19,
        (0.6, 0.8),
        Certified(0.6, 250.0),
        false,
    ),
    rec("B737", 445.0, 0.64, (0.7, 0.9), Wrap(0.8, 313.0), false),
    rec("B738", 450.0, 0.69, (0.7, 0.9), Wrap(0.8, 313.0), true),
    rec("B739", 450.0, 0.74, (0.6, 0.8), Wrap(0.8, 313.0), false),
    rec("B38M", 453.0, 0.59, (0.7, 0.9), Wrap(0.8, 313.0), false),
    rec(
        "B744",
        493.0,
        3.30,
        (0.4, 0.6),
        Certified(0.92, 365.0),
        false,
    ),
    rec(
        "B748",
        493.0,
        3.20,
        (0.4, 0.6),
        Certified(0.9, 365.0),
        false,
    ),
    rec(
        "B772",
        480.0,
        2.50,
        (0.5, 0.7),
        Certified(0.87, 330.0),
        false,
    ),
    rec("B77W", 484.0, 3.04, (0.5, 0.7), Wrap(0.86, 330.0), true),
    rec(
        "B788",
        488.0,
        1.55,
        (0.5, 0.7),
        Certified(0.9, 360.0),
        false,
    ),
    rec("B789", 490.0, 1.92, (0.5, 0.7), Certified(0.9, 360.0), true),
    // Estimate: A220-300, between the E195 and the A20N.
    rec(
        "BCS3",
        447.0,
        0.58,
        (0.7, 0.9),
        Certified(0.82, 330.0),
        false,
    ),
    rec(
        "C550",
        386.0,
        0.20,
        (0.8, 1.0),
        Certified(0.705, 262.0),
        true,
    ),
    rec(
        "CRJ9",
        447.0,
        0.50,
        (0.7, 0.9),
        Certified(0.85, 335.0),
        false,
    ),
    rec("E170", 440.0, 0.47, (0.7, 0.9), Wrap(0.79, 309.0), false),
    rec("E190", 444.0, 0.53, (0.7, 0.9), Wrap(0.79, 309.0), true),
    rec("E195", 444.0, 0.57, (0.7, 0.9), Wrap(0.79, 309.0), false),
];

/// Common variants flown as a row of [`TYPES`]: (variant, row). Same airframe family and
/// engine generation, so the row's speeds and a fuel flow within a few percent.
pub const FAMILIES: &[(&str, &str)] = &[
    ("A318", "A319"),
    ("A339", "A333"),
    ("A338", "A332"),
    ("A35K", "A359"),
    ("B736", "B737"),
    ("B37M", "B38M"),
    ("B39M", "B739"),
    ("B3XM", "B739"),
    ("B773", "B77W"),
    ("B77L", "B772"),
    ("B78X", "B789"),
    ("B743", "B744"),
    ("BCS1", "BCS3"),
    ("CRJ7", "CRJ9"),
    ("CRJX", "CRJ9"),
    ("E75L", "E170"),
    ("E75S", "E170"),
    ("E290", "E190"),
    ("E295", "E195"),
    ("AT72", "AT76"),
    ("AT73", "AT76"),
    ("AT75", "AT76"),
    ("C56X", "C550"),
    ("C560", "C550"),
];

/// ICAO wake turbulence category: what a type without a model falls back on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeCategory {
    Light,
    Medium,
    Heavy,
    Super,
}

impl WakeCategory {
    /// The calibrated row a type of this category flies as.
    fn fallback_icao(self) -> &'static str {
        match self {
            WakeCategory::Light => "C550",
            WakeCategory::Medium => "A320",
            WakeCategory::Heavy => "A333",
            WakeCategory::Super => "A388",
        }
    }
}

/// Wake categories of common designators that have no row or family here (ICAO Doc 8643).
/// Any designator not listed is taken as medium.
pub const WAKE_CATEGORIES: &[(&str, WakeCategory)] = &[
    ("C172", WakeCategory::Light),
    ("C208", WakeCategory::Light),
    ("C25A", WakeCategory::Light),
    ("C25B", WakeCategory::Light),
    ("C510", WakeCategory::Light),
    ("E55P", WakeCategory::Light),
    ("PA28", WakeCategory::Light),
    ("PC12", WakeCategory::Light),
    ("SR22", WakeCategory::Light),
    ("A306", WakeCategory::Heavy),
    ("A310", WakeCategory::Heavy),
    ("A342", WakeCategory::Heavy),
    ("A343", WakeCategory::Heavy),
    ("A346", WakeCategory::Heavy),
    ("B762", WakeCategory::Heavy),
    ("B763", WakeCategory::Heavy),
    ("B764", WakeCategory::Heavy),
    ("C17", WakeCategory::Heavy),
    ("IL76", WakeCategory::Heavy),
    ("MD11", WakeCategory::Heavy),
    ("A124", WakeCategory::Super),
    ("A225", WakeCategory::Super),
];

/// Where an aircraft's performance figures come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelSource {
    /// The designator's own row of [`TYPES`].
    Type,
    /// The row of the designator's family ([`FAMILIES`]).
    Family,
    /// The row of the designator's wake category.
    Fallback,
    /// Figures given in the request.
    Request,
}

/// The performance model an aircraft flies with, as reported in its advisory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PerformanceModel {
    pub source: ModelSource,
    /// The row's designator, or the requested type for [`ModelSource::Request`].
    pub model: String,
}

/// Looks a designator up in [`TYPES`] (case-insensitive).
pub fn lookup(icao: &str) -> Option<&'static TypeRecord> {
    TYPES.iter().find(|t| t.icao.eq_ignore_ascii_case(icao))
}

/// The wake category of a designator without a row or family: listed, or else medium.
pub fn wake_category(icao: &str) -> WakeCategory {
    WAKE_CATEGORIES
        .iter()
        .find(|(t, _)| t.eq_ignore_ascii_case(icao))
        .map_or(WakeCategory::Medium, |&(_, w)| w)
}

/// The row any designator flies as, and why; never fails.
pub fn resolve(icao: &str) -> (ModelSource, &'static TypeRecord) {
    if let Some(rec) = lookup(icao) {
        return (ModelSource::Type, rec);
    }
    let family = FAMILIES
        .iter()
        .find(|(variant, _)| variant.eq_ignore_ascii_case(icao))
        .and_then(|&(_, row)| lookup(row));
    if let Some(rec) = family {
        return (ModelSource::Family, rec);
    }
    let row = wake_category(icao).fallback_icao();
    // Every category's row is in the table (`every_fallback_row_is_in_the_table`); the A320
    // row is the last resort should one go missing.
    let rec = lookup(row).unwrap_or(&TYPES[A320_INDEX]);
    (ModelSource::Fallback, rec)
}

/// Index of the A320 row in [`TYPES`].
const A320_INDEX: usize = 4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibrated_flows_match_openap() {
        let expected = [
            ("A320", 450.0, 0.71),
            ("B738", 450.0, 0.69),
            ("E190", 444.0, 0.53),
            ("A333", 467.0, 1.53),
            ("B789", 490.0, 1.92),
            ("B77W", 484.0, 3.04),
            ("A388", 484.0, 3.70),
            ("C550", 386.0, 0.20),
        ];
        for (icao, v, ff) in expected {
            let perf = lookup(icao).expect("type in table").performance();
            let got = perf.fuel_flow_kg_per_s(v);
            assert!((got - ff).abs() / ff < 0.02, "{icao}: {got} vs {ff}");
        }
        let a320 = lookup("a320").expect("case-insensitive").performance();
        assert!((a320.fuel_kg_per_nm(450.0) - 5.68).abs() < 0.01);
    }

    /// BlueSky flies these types with OpenAP's WRAP envelope; its fastest true airspeeds at
    /// FL350 (clients/bluesky/README.md) are what may be ordered, within a knot.
    #[test]
    fn the_envelope_at_fl350_is_the_one_bluesky_flies() {
        let bluesky = [
            ("A320", 461.0),
            ("B738", 461.0),
            ("B77W", 496.0),
            ("A333", 478.0),
            ("E190", 455.0),
        ];
        for (icao, kt) in bluesky {
            let got = lookup(icao).expect("type").max_speed_at_kt(35_000.0);
            assert!((got - kt).abs() <= 1.0, "{icao}: {got} vs {kt}");
        }
        // Lower down the CAS limit binds: 317 kt CAS at FL250 is about 455 kt TAS.
        let a320 = lookup("A320").expect("type");
        assert!(a320.max_speed_at_kt(25_000.0) < a320.max_speed_at_kt(30_000.0) + 1.0);
    }

    #[test]
    fn fuel_per_nm_is_lowest_at_cruise() {
        for t in TYPES {
            let p = t.performance();
            let at = p.fuel_kg_per_nm(p.cruise_speed_kt);
            assert!(p.fuel_kg_per_nm(p.cruise_speed_kt * 0.9) > at, "{}", t.icao);
            assert!(
                p.fuel_kg_per_nm(p.cruise_speed_kt * 1.05) > at,
                "{}",
                t.icao
            );
            assert!(p.invalid_field().is_none(), "{}", t.icao);
        }
    }

    #[test]
    fn simpson_matches_fine_quadrature() {
        let p = lookup("A320").expect("type").performance();
        let (v0, v1, d) = (450.0, 400.0, 70.0);
        let n = 100_000;
        let fine: f64 = (0..n)
            .map(|i| {
                let t = (i as f64 + 0.5) / n as f64;
                p.fuel_flow_kg_per_s(v0 + (v1 - v0) * t) * d / n as f64
            })
            .sum();
        assert!((p.fuel_kg_linear(v0, v1, d) - fine).abs() < 1e-6);
    }

    #[test]
    fn table_has_the_required_types() {
        for icao in [
            "A319", "A320", "A321", "A20N", "B737", "B738", "B739", "B38M", "E170", "E190", "E195",
            "CRJ9", "A332", "A333", "A359", "B772", "B77W", "B788", "B789", "B744", "B748", "A388",
            "C550",
        ] {
            assert!(lookup(icao).is_some(), "{icao}");
        }
        assert!(lookup("XXXX").is_none());
        assert!(lookup("ZZZZ").is_none());
    }

    #[test]
    fn every_designator_resolves() {
        let cases = [
            ("A320", ModelSource::Type, "A320"),
            ("a21n", ModelSource::Type, "A21N"),
            ("B39M", ModelSource::Family, "B739"),
            ("E75L", ModelSource::Family, "E170"),
            ("BCS1", ModelSource::Family, "BCS3"),
            ("CRJ7", ModelSource::Family, "CRJ9"),
            ("AT75", ModelSource::Family, "AT76"),
            ("B78X", ModelSource::Family, "B789"),
            ("A35K", ModelSource::Family, "A359"),
            ("XXXX", ModelSource::Fallback, "A320"),
            ("ZZZZ", ModelSource::Fallback, "A320"),
            ("SR22", ModelSource::Fallback, "C550"),
            ("B763", ModelSource::Fallback, "A333"),
            ("A124", ModelSource::Fallback, "A388"),
        ];
        for (icao, source, row) in cases {
            let (got_source, rec) = resolve(icao);
            assert_eq!((got_source, rec.icao), (source, row), "{icao}");
        }
    }

    #[test]
    fn every_fallback_row_is_in_the_table() {
        assert_eq!(TYPES[A320_INDEX].icao, "A320");
        for w in [
            WakeCategory::Light,
            WakeCategory::Medium,
            WakeCategory::Heavy,
            WakeCategory::Super,
        ] {
            assert!(lookup(w.fallback_icao()).is_some(), "{w:?}");
        }
        for (variant, row) in FAMILIES {
            assert!(lookup(variant).is_none(), "{variant} has its own row");
            assert!(lookup(row).is_some(), "{variant} -> {row}");
        }
        for (icao, _) in WAKE_CATEGORIES {
            assert_eq!(resolve(icao).0, ModelSource::Fallback, "{icao}");
        }
    }

    #[test]
    fn widening_keeps_the_table_envelope_and_adds_the_state() {
        let p = lookup("A320").expect("type").performance();
        let fast = p.widened_to(491.0);
        assert_eq!(
            (fast.min_speed_kt, fast.max_speed_kt),
            (p.min_speed_kt, 491.0)
        );
        let slow = p.widened_to(300.0);
        assert_eq!(
            (slow.min_speed_kt, slow.max_speed_kt),
            (300.0, p.max_speed_kt)
        );
        assert_eq!(p.widened_to(450.0), p);
        assert!(fast.invalid_field().is_none());
    }

    #[test]
    fn figures_no_aircraft_has_are_refused() {
        let p = lookup("A320").expect("type").performance();
        let crawl = Performance {
            min_speed_kt: 1e-300,
            cruise_speed_kt: 1e-300,
            max_speed_kt: 1e-299,
            ..p
        };
        assert_eq!(crawl.invalid_field().map(|f| f.0), Some("min_speed_kt"));
        let rocket = Performance {
            max_speed_kt: 701.0,
            ..p
        };
        assert_eq!(rocket.invalid_field().map(|f| f.0), Some("max_speed_kt"));
    }
}
