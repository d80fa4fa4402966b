//! Aircraft performance: speed envelope, acceleration, vertical rates, and the paper's fuel
//! model.
//!
//! The service costs fuel with the per-type tables of [`super::fuel`] (issue 26: OpenAP 2.6.2
//! across speeds, levels and masses). The parabola below is the paper's model, kept for the
//! paper's comparisons (`--profile paper`), and so are the level-change corrections of
//! [`VerticalPerformance`]: the tables need neither.
//!
//! # Fuel model (the paper's)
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
//! E170, a BCS1 as the BCS3, an AT46 as the AT45); anything else falls back by engine class
//! and wake category (`Fallback`, [`fallback_icao`]): those of the designators in
//! [`STAND_INS`] (ICAO Doc 8643), else a medium jet, the most common en route. Jets fly as
//! the C550 (light), A320 (medium), A333 (heavy), A388 (super); turboprops as the AT45
//! (light), AT76 (medium), DH8D (heavier), never as a jet. There is no piston row: a piston
//! flies as the AT45, the smallest propeller row. `ZZZZ` ("type not designated") is a
//! medium jet's fallback. The source is reported with every advisory, so that
//! a guessed model is never silent.
//!
//! # The envelope limits the orders, never the state
//! The table's envelope bounds the speeds the service may *order*. An aircraft reported
//! outside it (a tailwind, an old table, a fast pilot) is flying that speed, so
//! [`Performance::widened_to`] stretches the envelope to include it: the do-nothing trajectory
//! stays legal, speed reductions from it are offered, and no speed-up is ever ordered above
//! `max(current, table max)`.
//!
//! # Vertical performance (issue 13)
//! [`VerticalPerformance`] holds, per type, the ceiling, the climb and descent rates at the
//! cruise levels and how the fuel flow changes with the level and the vertical rate. All from
//! OpenAP 2.6.2 (`pip install openap==2.6.2`; `scripts/openap_vertical.py` prints the figures),
//! at mid mass (OEW plus half of MTOW less OEW) and the type's cruise TAS:
//! - the ceiling: OpenAP's `ceiling` (`prop.aircraft`), rounded to the foot;
//! - the rates: WRAP's constant-Mach climb and descent (`climb_vs_conmach`,
//!   `descent_vs_conmach`, their default), the phase flown above the crossover altitude
//!   (about FL290), so at the levels orders are given. The climb rate is taken at FL350 and
//!   falls linearly to zero at the ceiling (a ceiling is the level of a residual climb rate),
//!   never below [`MIN_CLIMB_FPM`]; the descent rate is the same at every level (idle thrust);
//! - the fuel flow of level flight relative to FL350, `g(h) = 1 + a x + b x^2` with
//!   `x = (h - 35,000) / 1,000`: `a` and `b` fit OpenAP's `FuelFlow.enroute` at FL310, FL350
//!   and FL390 (exactly at the three, within 0.2 % at FL330 and FL370). A lower level costs
//!   more per NM (an A320 burns 6.2 % more at FL310 than at FL350);
//! - the fuel flow of a climb, `1 + c r / 1,000` times level flight at climb rate `r` ft/min
//!   (OpenAP at 1,500 ft/min); of a descent, `1 - c |r| / 1,000`, never below OpenAP's idle
//!   descent at 2,000 ft/min. So the fuel a climb costs over level flight, `c ff dh / 1,000`
//!   per minute-of-feet, does not depend on its rate, and a descent gives back what the climb
//!   cost (energy), no more: OpenAP's idle figure alone would make a descent and a climb back
//!   save fuel.
//!
//! Two corrections keep level changes honest. OpenAP's mid-mass flows keep falling up to
//! FL390, so any climb would pay for itself within minutes, which no crew's choice of level
//! shows: the requested level is taken as the optimum for the aircraft's actual mass, and the
//! curve is mirrored above it (FL370 costs per NM what FL330 costs for an aircraft asking for
//! FL350). And an aircraft leaving at another level than its own profile's is charged (or
//! credited) the fuel of the way back to it ([`VerticalPerformance::return_fuel_kg`]): a
//! descent would otherwise save in this sector what the climb back costs in the next. The
//! types OpenAP does not have fly as the calibrated type of their
//! size in [`VERTICAL_NEIGHBOURS`] (the ATR 72 has its own estimate, a turboprop's).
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
    limits: SpeedLimits,
    openap: bool,
) -> TypeRecord {
    let (max_mach, max_cas_kt) = match limits {
        SpeedLimits::Wrap(m, cas) | SpeedLimits::Cruise(m, cas) => (m, cas),
        SpeedLimits::Certified(mmo, vmo) => (mmo - MMO_MARGIN, vmo - VMO_MARGIN_KT),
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
enum SpeedLimits {
    /// OpenAP WRAP's cruise maxima: Mach, CAS (kt).
    Wrap(f64, f64),
    /// The type certificate's MMO and VMO (kt CAS).
    Certified(f64, f64),
    /// A turboprop's published maximum cruise speed (power-limited, well below its VMO), as
    /// a Mach number and a CAS (kt): the CAS binds at its usual cruise level, the Mach above.
    Cruise(f64, f64),
}
use SpeedLimits::{Certified, Cruise, Wrap};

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
    // Estimate: ATR 42-600, about 600 kg/h at 280 kt TAS; maximum cruise 300 kt at FL170.
    rec("AT45", 280.0, 0.166, (0.6, 0.8), Cruise(0.48, 232.0), false),
    // Estimate: ATR 72-600 at FL250, about 700 kg/h at 275 kt TAS; maximum cruise 276 kt at
    // FL170 (215 kt CAS), about Mach 0.45 above.
    rec("AT76", 275.0, 0.19, (0.6, 0.8), Cruise(0.45, 215.0), false),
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
    // Estimate: Dash 8-400 (Q400), about 800 kg/h at 310 kt TAS; maximum cruise 360 kt at
    // FL250 (Mach 0.60; 261 kt CAS, its VMO 286 less the margin, binds lower down).
    rec("DH8D", 310.0, 0.22, (0.6, 0.8), Cruise(0.6, 261.0), false),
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
    ("AT43", "AT45"),
    ("AT44", "AT45"),
    ("AT46", "AT45"),
    ("C56X", "C550"),
    ("C560", "C550"),
];

pub use super::fuel::EngineClass;

/// ICAO wake turbulence category: with the engine class, what a type without a model falls
/// back on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeCategory {
    Light,
    Medium,
    Heavy,
    Super,
}

/// The row a type without one of its own flies as: the closest row of its engine class
/// and size (wake category). There is no piston row: a piston flies as the smallest
/// turboprop, never as a jet.
pub fn fallback_icao(wake: WakeCategory, class: EngineClass) -> &'static str {
    match (class, wake) {
        (EngineClass::Jet, WakeCategory::Light) => "C550",
        (EngineClass::Jet, WakeCategory::Medium) => "A320",
        (EngineClass::Jet, WakeCategory::Heavy) => "A333",
        (EngineClass::Jet, WakeCategory::Super) => "A388",
        (EngineClass::Turboprop, WakeCategory::Light) | (EngineClass::Piston, _) => "AT45",
        (EngineClass::Turboprop, WakeCategory::Medium) => "AT76",
        (EngineClass::Turboprop, _) => "DH8D",
    }
}

use WakeCategory::{Heavy, Light, Medium, Super};

/// Wake category and engine class of common designators that have no row or family here
/// (ICAO Doc 8643). Any designator not listed is taken as a medium jet.
pub const STAND_INS: &[(&str, WakeCategory, EngineClass)] = &[
    ("C172", Light, EngineClass::Piston),
    ("C182", Light, EngineClass::Piston),
    ("DA40", Light, EngineClass::Piston),
    ("DA42", Light, EngineClass::Piston),
    ("P28A", Light, EngineClass::Piston),
    ("PA28", Light, EngineClass::Piston),
    ("PA34", Light, EngineClass::Piston),
    ("SR22", Light, EngineClass::Piston),
    ("B350", Light, EngineClass::Turboprop),
    ("BE20", Light, EngineClass::Turboprop),
    ("C208", Light, EngineClass::Turboprop),
    ("P180", Light, EngineClass::Turboprop),
    ("PC12", Light, EngineClass::Turboprop),
    ("TBM9", Light, EngineClass::Turboprop),
    ("D328", Medium, EngineClass::Turboprop),
    ("DH8A", Medium, EngineClass::Turboprop),
    ("DH8B", Medium, EngineClass::Turboprop),
    ("DH8C", Medium, EngineClass::Turboprop),
    ("E120", Medium, EngineClass::Turboprop),
    ("F50", Medium, EngineClass::Turboprop),
    ("JS41", Medium, EngineClass::Turboprop),
    ("SF34", Medium, EngineClass::Turboprop),
    ("SW4", Medium, EngineClass::Turboprop),
    ("C130", Medium, EngineClass::Turboprop),
    ("A400", Heavy, EngineClass::Turboprop),
    ("C25A", Light, EngineClass::Jet),
    ("C25B", Light, EngineClass::Jet),
    ("C510", Light, EngineClass::Jet),
    ("E55P", Light, EngineClass::Jet),
    ("A306", Heavy, EngineClass::Jet),
    ("A310", Heavy, EngineClass::Jet),
    ("A342", Heavy, EngineClass::Jet),
    ("A343", Heavy, EngineClass::Jet),
    ("A346", Heavy, EngineClass::Jet),
    ("B762", Heavy, EngineClass::Jet),
    ("B763", Heavy, EngineClass::Jet),
    ("B764", Heavy, EngineClass::Jet),
    ("C17", Heavy, EngineClass::Jet),
    ("IL76", Heavy, EngineClass::Jet),
    ("MD11", Heavy, EngineClass::Jet),
    ("A124", Super, EngineClass::Jet),
    ("A225", Super, EngineClass::Jet),
];

/// Where an aircraft's performance figures come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelSource {
    /// The designator's own row of [`TYPES`].
    Type,
    /// The row of the designator's family ([`FAMILIES`]).
    Family,
    /// The row of the designator's engine class and wake category.
    Fallback,
    /// Figures given in the request.
    Request,
}

/// The performance model an aircraft flies with, as reported in its advisory.
#[derive(Debug, Clone, PartialEq)]
pub struct PerformanceModel {
    pub source: ModelSource,
    /// The row's designator, or the requested type for [`ModelSource::Request`].
    pub model: String,
    /// What its fuel is costed with: its row's table, or the paper's model (also whenever
    /// the request gives the figures).
    pub fuel_model: super::fuel::FuelModel,
    /// Where the fuel figures come from: the table's note, or [`PAPER_FUEL_SOURCE`].
    pub fuel_source: String,
    /// The mass the table is read at (`None`: the paper's model, which has no mass).
    pub mass_kg: Option<f64>,
    /// True when the request gave the mass; else the table's reference mass.
    pub mass_given: bool,
}

/// The paper's fuel model, as `fuel_source` names it.
pub const PAPER_FUEL_SOURCE: &str = "the paper's model: fuel per NM a parabola around the \
    cruise speed (curvature 2), calibrated to OpenAP at FL350, mid mass; level changes from \
    OpenAP 2.6.2 rates (scripts/openap_vertical.py)";

/// Looks a designator up in [`TYPES`] (case-insensitive).
pub fn lookup(icao: &str) -> Option<&'static TypeRecord> {
    TYPES.iter().find(|t| t.icao.eq_ignore_ascii_case(icao))
}

/// The wake category and engine class of a designator without a row or family: listed, or
/// else a medium jet.
pub fn stand_in_class(icao: &str) -> (WakeCategory, EngineClass) {
    STAND_INS
        .iter()
        .find(|(t, _, _)| t.eq_ignore_ascii_case(icao))
        .map_or((Medium, EngineClass::Jet), |&(_, w, c)| (w, c))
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
    let (wake, class) = stand_in_class(icao);
    let row = fallback_icao(wake, class);
    // Every category's row is in the table (`every_fallback_row_is_in_the_table`); the A320
    // row is the last resort should one go missing.
    let rec = lookup(row).unwrap_or(&TYPES[A320_INDEX]);
    (ModelSource::Fallback, rec)
}

/// Index of the A320 row in [`TYPES`].
const A320_INDEX: usize = 4;

/// The slowest climb rate taken near a ceiling, ft/min: what ATC expects as a minimum.
pub const MIN_CLIMB_FPM: f64 = 500.0;

/// The descent rate of OpenAP's idle descent figure, ft/min.
pub const IDLE_DESCENT_FPM: f64 = 2_000.0;

/// How a type climbs, descends and burns fuel away from FL350 (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerticalPerformance {
    pub ceiling_ft: f64,
    /// Climb rate at FL350, ft/min.
    pub climb_fpm: f64,
    /// Descent rate, ft/min (positive).
    pub descent_fpm: f64,
    /// `a`: relative change of the level fuel flow per 1,000 ft above FL350.
    pub fuel_per_kft: f64,
    /// `b`: its curvature, per (1,000 ft)^2.
    pub fuel_per_kft2: f64,
    /// `c`: relative extra fuel flow per 1,000 ft/min of climb.
    pub climb_fuel_per_kfpm: f64,
    /// Fuel flow of a descent at [`IDLE_DESCENT_FPM`] over level flight's.
    pub idle_descent_ratio: f64,
}

const fn vrec(
    icao: &'static str,
    ceiling_ft: f64,
    (climb_fpm, descent_fpm): (f64, f64),
    (fuel_per_kft, fuel_per_kft2): (f64, f64),
    (climb_fuel_per_kfpm, idle_descent_ratio): (f64, f64),
) -> (&'static str, VerticalPerformance) {
    (
        icao,
        VerticalPerformance {
            ceiling_ft,
            climb_fpm,
            descent_fpm,
            fuel_per_kft,
            fuel_per_kft2,
            climb_fuel_per_kfpm,
            idle_descent_ratio,
        },
    )
}

/// OpenAP 2.6.2's figures (module doc): ceiling, (climb, descent) ft/min, the level fuel
/// flow's (a, b), the climb's c and the idle descent's ratio.
pub const VERTICAL_TYPES: &[(&str, VerticalPerformance)] = &[
    vrec(
        "A320",
        41_010.0,
        (1039.0, 1134.0),
        (-0.01351, 0.0005),
        (0.3508, 0.3215),
    ),
    vrec(
        "B738",
        41_010.0,
        (1220.0, 1142.0),
        (-0.01486, 0.00057),
        (0.3802, 0.312),
    ),
    vrec(
        "E190",
        41_010.0,
        (949.0, 1033.0),
        (-0.015, 0.00038),
        (0.2882, 0.3706),
    ),
    vrec(
        "A333",
        41_010.0,
        (898.0, 1215.0),
        (-0.01846, 0.00063),
        (0.418, 0.3046),
    ),
    vrec(
        "B789",
        42_979.0,
        (1191.0, 1409.0),
        (-0.01484, 0.0005),
        (0.3182, 0.3518),
    ),
    vrec(
        "B77W",
        42_979.0,
        (1134.0, 1386.0),
        (-0.01013, 0.00062),
        (0.3176, 0.3647),
    ),
    vrec(
        "A388",
        42_979.0,
        (1094.0, 1193.0),
        (-0.00629, 0.0007),
        (0.3597, 0.2811),
    ),
    // OpenAP has no WRAP kinematics for the C550: the rates are the E190's (its synonym).
    vrec(
        "C550",
        42_979.0,
        (949.0, 1033.0),
        (-0.02928, -0.00031),
        (0.1376, 0.6593),
    ),
    // Estimate, not OpenAP's: ATR 72-600, ceiling 25,000 ft, climbing 1,000 ft/min near its
    // cruise level, a turboprop's flatter fuel flow with level.
    vrec("AT76", 25_000.0, (1000.0, 1200.0), (-0.01, 0.0), (0.3, 0.4)),
    // Estimates alike: ATR 42-600 (ceiling 25,000 ft) and Dash 8-400 (27,000 ft, about
    // 1,000 ft/min near it), the ATR 72's fuel shape (the paper's model only).
    vrec("AT45", 25_000.0, (1000.0, 1200.0), (-0.01, 0.0), (0.3, 0.4)),
    vrec("DH8D", 27_000.0, (1000.0, 1500.0), (-0.01, 0.0), (0.3, 0.4)),
];

/// Rows of [`TYPES`] without vertical figures of their own, and the calibrated type whose
/// figures they use (same size and engine generation).
pub const VERTICAL_NEIGHBOURS: &[(&str, &str)] = &[
    ("A19N", "A320"),
    ("A20N", "A320"),
    ("A21N", "A320"),
    ("A319", "A320"),
    ("A321", "A320"),
    ("A332", "A333"),
    ("A359", "B789"),
    ("B737", "B738"),
    ("B739", "B738"),
    ("B38M", "B738"),
    ("B744", "B77W"),
    ("B748", "B77W"),
    ("B772", "B77W"),
    ("B788", "B789"),
    ("BCS3", "E190"),
    ("CRJ9", "E190"),
    ("E170", "E190"),
    ("E195", "E190"),
];

/// The vertical figures of a row of [`TYPES`] (by its designator); the A320's for a row
/// with neither figures nor neighbour (none: `every_row_has_vertical_figures`).
pub fn vertical_of(row_icao: &str) -> VerticalPerformance {
    let own = |icao: &str| {
        VERTICAL_TYPES
            .iter()
            .find(|(t, _)| t.eq_ignore_ascii_case(icao))
            .map(|&(_, v)| v)
    };
    own(row_icao)
        .or_else(|| {
            VERTICAL_NEIGHBOURS
                .iter()
                .find(|(t, _)| t.eq_ignore_ascii_case(row_icao))
                .and_then(|&(_, n)| own(n))
        })
        .unwrap_or(VERTICAL_TYPES[0].1)
}

impl VerticalPerformance {
    /// The highest whole thousand of feet at or below the ceiling.
    pub fn highest_level_ft(&self) -> f64 {
        (self.ceiling_ft / 1000.0).floor() * 1000.0
    }

    /// Climb rate at `alt_ft`, ft/min.
    pub fn climb_fpm_at(&self, alt_ft: f64) -> f64 {
        let span = (self.ceiling_ft - REFERENCE_LEVEL_FT).max(1000.0);
        (self.climb_fpm * (self.ceiling_ft - alt_ft) / span)
            .clamp(MIN_CLIMB_FPM, 2.0 * self.climb_fpm)
    }

    /// Level fuel flow at `alt_ft` over FL350's, for an aircraft requesting `requested_ft`
    /// (its optimum: the curve mirrored above it, module doc).
    pub fn level_factor(&self, alt_ft: f64, requested_ft: f64) -> f64 {
        let mirrored = requested_ft - (alt_ft - requested_ft).abs();
        let x = (mirrored - REFERENCE_LEVEL_FT) / 1000.0;
        (1.0 + self.fuel_per_kft * x + self.fuel_per_kft2 * x * x).max(0.5)
    }

    /// Fuel flow at vertical rate `rate_fpm` over level flight's.
    pub fn rate_factor(&self, rate_fpm: f64) -> f64 {
        let k = self.climb_fuel_per_kfpm * rate_fpm / 1000.0;
        (1.0 + k).max(self.idle_descent_ratio)
    }

    /// The fuel of the way back from `alt_ft` to `own_ft` (the level its own profile has
    /// then) at a true airspeed of `speed_kt`, over level flight: positive from below (a climb
    /// costs `c ff dh` per 1,000 ft/min), negative from above (the descent gives it back).
    pub fn return_fuel_kg(
        &self,
        perf: &Performance,
        speed_kt: f64,
        alt_ft: f64,
        own_ft: f64,
    ) -> f64 {
        let dh_ft = own_ft - alt_ft;
        // At rate r the extra flow c r / 1,000 lasts 60 dh / r seconds: c ff dh 60 / 1,000.
        perf.fuel_flow_kg_per_s(speed_kt) * self.climb_fuel_per_kfpm * dh_ft * 60.0 / 1000.0
    }

    /// Fuel burned over `duration_s` while the speed goes linearly from `v0_kt` to `v1_kt`
    /// and the altitude from `alt0_ft` at `rate_fpm`, for an aircraft requesting
    /// `requested_ft`. Level flight at FL350 is exactly [`Performance::fuel_kg_linear`].
    #[allow(clippy::too_many_arguments)]
    pub fn fuel_kg(
        &self,
        perf: &Performance,
        (v0_kt, v1_kt): (f64, f64),
        alt0_ft: f64,
        rate_fpm: f64,
        duration_s: f64,
        requested_ft: f64,
    ) -> f64 {
        let vertical = self.rate_factor(rate_fpm);
        if rate_fpm == 0.0 {
            let level = self.level_factor(alt0_ft, requested_ft);
            return perf.fuel_kg_linear(v0_kt, v1_kt, duration_s) * level * vertical;
        }
        // The flow is a product of a cubic (speed) and a quadratic (level) in time, except
        // across the requested level: three-point Gauss-Legendre is exact to degree five.
        const NODES: [(f64, f64); 3] = [
            (-0.774_596_669_241_483_4, 5.0 / 9.0),
            (0.0, 8.0 / 9.0),
            (0.774_596_669_241_483_4, 5.0 / 9.0),
        ];
        let half = 0.5 * duration_s;
        NODES
            .iter()
            .map(|&(x, w)| {
                let t = half * (1.0 + x);
                let v = v0_kt + (v1_kt - v0_kt) * t / duration_s.max(f64::MIN_POSITIVE);
                let alt = alt0_ft + rate_fpm * t / 60.0;
                w * perf.fuel_flow_kg_per_s(v) * self.level_factor(alt, requested_ft)
            })
            .sum::<f64>()
            * half
            * vertical
    }
}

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

    /// OpenAP 2.6.2 at mid mass (`scripts/openap_vertical.py`): the level fuel flow at FL350,
    /// FL310 and FL390, the flow climbing at 1,500 ft/min and descending at 2,000 ft/min at FL350
    /// (kg/s, at 450 kt, the C550 at 386), the constant-Mach climb and descent rates (ft/min)
    /// and the ceiling (ft). The model matches them within 2 %.
    #[test]
    fn vertical_figures_match_openap() {
        #[rustfmt::skip]
        let openap = [
            ("A320", 0.711, [0.755, 0.678, 1.085, 0.229], 1039.0, 1134.0, 41_010.0),
            ("B738", 0.687, [0.734, 0.652, 1.078, 0.214], 1220.0, 1142.0, 41_010.0),
            ("E190", 0.535, [0.570, 0.506, 0.766, 0.198], 949.0, 1033.0, 41_010.0),
            ("A333", 1.472, [1.595, 1.378, 2.395, 0.448], 898.0, 1215.0, 41_010.0),
            ("B789", 1.782, [1.902, 1.691, 2.633, 0.627], 1191.0, 1409.0, 42_979.0),
            ("B77W", 2.901, [3.048, 2.813, 4.284, 1.058], 1134.0, 1386.0, 42_979.0),
            ("A388", 3.573, [3.703, 3.524, 5.501, 1.004], 1094.0, 1193.0, 42_979.0),
            ("C550", 0.202, [0.225, 0.177, 0.244, 0.133], 949.0, 1033.0, 42_979.0),
        ];
        let close = |got: f64, want: f64, what: &str| {
            assert!((got - want).abs() / want < 0.02, "{what}: {got} vs {want}");
        };
        for (icao, ff350, [ff310, ff390, climb, descent], climb_fpm, descent_fpm, ceiling) in openap
        {
            let vp = vertical_of(icao);
            // The table's own FL350 flow is `calibrated_flows_match_openap`'s; the shape with
            // level and rate is compared on OpenAP's FL350 figure.
            // The requested level is the optimum: FL390 is compared as requested there.
            close(
                ff350 * vp.level_factor(31_000.0, 35_000.0),
                ff310,
                &format!("{icao} FL310"),
            );
            close(
                ff350 * vp.level_factor(39_000.0, 39_000.0),
                ff390,
                &format!("{icao} FL390"),
            );
            close(
                ff350 * vp.rate_factor(1_500.0),
                climb,
                &format!("{icao} climb"),
            );
            // Idle is OpenAP's descent at 2,000 ft/min; above idle a descent gives back what
            // a climb at the same rate costs.
            close(
                ff350 * vp.idle_descent_ratio,
                descent,
                &format!("{icao} idle"),
            );
            assert!(vp.rate_factor(-2_000.0) >= vp.idle_descent_ratio);
            let r = 500.0;
            if vp.rate_factor(-r) > vp.idle_descent_ratio {
                assert!((vp.rate_factor(-r) + vp.rate_factor(r) - 2.0).abs() < 1e-12);
            }
            close(
                vp.climb_fpm_at(35_000.0),
                climb_fpm,
                &format!("{icao} climb rate"),
            );
            close(vp.descent_fpm, descent_fpm, &format!("{icao} descent rate"));
            close(vp.ceiling_ft, ceiling, &format!("{icao} ceiling"));
            // The requested level is the optimum: the curve mirrored above it.
            assert_eq!(
                vp.level_factor(37_000.0, 35_000.0),
                vp.level_factor(33_000.0, 35_000.0)
            );
            assert!(vp.level_factor(33_000.0, 35_000.0) > 1.0);
        }
        for t in TYPES {
            let vp = vertical_of(t.icao);
            assert!(
                VERTICAL_TYPES.iter().any(|(i, _)| *i == t.icao)
                    || VERTICAL_NEIGHBOURS.iter().any(|(i, _)| *i == t.icao),
                "{} has no vertical figures",
                t.icao
            );
            assert!(vp.climb_fpm_at(vp.ceiling_ft) >= MIN_CLIMB_FPM);
        }
    }

    /// The fuel of a climbing or descending leg integrates the flow exactly where it is a
    /// polynomial (below the requested level), and is the level formula when level.
    #[test]
    fn vertical_fuel_matches_fine_quadrature() {
        let p = lookup("A320").expect("type").performance();
        let vp = vertical_of("A320");
        let (v0, v1, d, alt0, rate) = (450.0, 420.0, 90.0, 35_000.0, -1_134.0);
        let n = 100_000;
        let fine: f64 = (0..n)
            .map(|i| {
                let t = (i as f64 + 0.5) / n as f64 * d;
                let v = v0 + (v1 - v0) * t / d;
                let alt = alt0 + rate * t / 60.0;
                p.fuel_flow_kg_per_s(v) * vp.level_factor(alt, 35_000.0) * vp.rate_factor(rate) * d
                    / n as f64
            })
            .sum();
        let got = vp.fuel_kg(&p, (v0, v1), alt0, rate, d, 35_000.0);
        assert!((got - fine).abs() < 1e-6, "{got} vs {fine}");
        let level = vp.fuel_kg(&p, (v0, v1), 35_000.0, 0.0, d, 35_000.0);
        assert_eq!(level, p.fuel_kg_linear(v0, v1, d));
    }

    #[test]
    fn fuel_per_nm_is_lowest_at_cruise() {
        // The paper's model; a turboprop at its own levels (FL350 is above its ceiling).
        for t in TYPES {
            let turboprop = vertical_of(t.icao).ceiling_ft < REFERENCE_LEVEL_FT;
            let p = t.performance_at(if turboprop {
                17_000.0
            } else {
                REFERENCE_LEVEL_FT
            });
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
            ("SR22", ModelSource::Fallback, "AT45"),
            ("C25A", ModelSource::Fallback, "C550"),
            ("DH8C", ModelSource::Fallback, "AT76"),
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
        for w in [Light, Medium, Heavy, Super] {
            for class in [
                EngineClass::Jet,
                EngineClass::Turboprop,
                EngineClass::Piston,
            ] {
                let row = fallback_icao(w, class);
                assert!(lookup(row).is_some(), "{w:?} {class:?}");
                // Never a jet for a propeller aircraft, never a propeller for a jet.
                let row_class = super::super::fuel::table(row).map(|t| t.engine_class);
                let jet = class == EngineClass::Jet;
                assert_eq!(row_class == Some(EngineClass::Jet), jet, "{w:?} {class:?}");
            }
        }
        for (variant, row) in FAMILIES {
            assert!(lookup(variant).is_none(), "{variant} has its own row");
            assert!(lookup(row).is_some(), "{variant} -> {row}");
        }
        for (icao, _, _) in STAND_INS {
            assert_eq!(resolve(icao).0, ModelSource::Fallback, "{icao}");
        }
    }

    /// Every row has a fuel table of its own engine class (issue 26).
    #[test]
    fn every_row_has_a_fuel_table() {
        for t in TYPES {
            let table = super::super::fuel::table(t.icao);
            assert!(table.is_some(), "{} has no fuel table", t.icao);
        }
        for icao in ["AT45", "AT76", "DH8D"] {
            let class = super::super::fuel::table(icao).map(|t| t.engine_class);
            assert_eq!(class, Some(EngineClass::Turboprop), "{icao}");
        }
    }

    /// The DH8D at FL250 was ordered MACH .65 (391 kt): a turboprop flies its own
    /// envelope now, at most its published maximum cruise speed (360 kt at FL250).
    #[test]
    fn turboprops_fly_a_turboprops_envelope() {
        let (source, dh8d) = resolve("DH8D");
        assert_eq!((source, dh8d.icao), (ModelSource::Type, "DH8D"));
        let top = dh8d.max_speed_at_kt(25_000.0);
        assert!((355.0..=365.0).contains(&top), "{top}");
        let at76 = lookup("AT76").expect("AT76").max_speed_at_kt(17_000.0);
        assert!((270.0..=280.0).contains(&at76), "{at76}");
        assert_eq!(resolve("SF34").1.icao, "AT76");
        assert_eq!(resolve("PC12").1.icao, "AT45");
        assert_eq!(resolve("AT46").1.icao, "AT45");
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
