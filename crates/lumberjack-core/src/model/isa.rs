//! The ICAO Standard Atmosphere (ISO 2533, up to 20 km): the speed of sound and the pressure at
//! a pressure altitude, and the conversions between true airspeed, Mach number and calibrated
//! airspeed that speed orders and the type's Mach and CAS limits need. Arithmetic only.

const T0_K: f64 = 288.15;
const P0_PA: f64 = 101_325.0;
const LAPSE_K_PER_M: f64 = 0.0065;
const TROPOPAUSE_M: f64 = 11_000.0;
const R_J_PER_KG_K: f64 = 287.052_87;
const GAMMA: f64 = 1.4;
const G_MPS2: f64 = 9.806_65;
const M_PER_FT: f64 = 0.3048;
const KT_PER_MPS: f64 = 3600.0 / 1852.0;

/// Speed orders are given as a Mach number from this level up, in knots IAS below it (the
/// airliners' crossover altitude lies between FL260 and FL330 at normal speeds; controllers
/// switch to Mach at the upper airspace boundary, FL245 in most of Europe).
pub const MACH_FROM_FT: f64 = 24_500.0;

fn temperature_k(alt_ft: f64) -> f64 {
    let h = (alt_ft * M_PER_FT).min(TROPOPAUSE_M);
    T0_K - LAPSE_K_PER_M * h
}

fn pressure_pa(alt_ft: f64) -> f64 {
    let h = alt_ft * M_PER_FT;
    let exponent = G_MPS2 / (LAPSE_K_PER_M * R_J_PER_KG_K);
    if h <= TROPOPAUSE_M {
        P0_PA * (temperature_k(alt_ft) / T0_K).powf(exponent)
    } else {
        let t11 = T0_K - LAPSE_K_PER_M * TROPOPAUSE_M;
        let p11 = P0_PA * (t11 / T0_K).powf(exponent);
        p11 * (-G_MPS2 * (h - TROPOPAUSE_M) / (R_J_PER_KG_K * t11)).exp()
    }
}

/// The speed of sound at `alt_ft`, kt.
pub fn speed_of_sound_kt(alt_ft: f64) -> f64 {
    (GAMMA * R_J_PER_KG_K * temperature_k(alt_ft)).sqrt() * KT_PER_MPS
}

pub fn tas_of_mach_kt(mach: f64, alt_ft: f64) -> f64 {
    mach * speed_of_sound_kt(alt_ft)
}

pub fn mach_of_tas(tas_kt: f64, alt_ft: f64) -> f64 {
    tas_kt / speed_of_sound_kt(alt_ft)
}

/// Impact pressure over static pressure for a Mach number (subsonic, isentropic).
fn impact_ratio(mach: f64) -> f64 {
    (1.0 + 0.2 * mach * mach).powf(3.5) - 1.0
}

fn mach_of_impact_ratio(qc_over_p: f64) -> f64 {
    (5.0 * ((qc_over_p + 1.0).powf(2.0 / 7.0) - 1.0)).sqrt()
}

/// True airspeed of a calibrated airspeed at `alt_ft`, kt.
pub fn tas_of_cas_kt(cas_kt: f64, alt_ft: f64) -> f64 {
    let a0 = speed_of_sound_kt(0.0);
    let qc = P0_PA * impact_ratio(cas_kt / a0);
    tas_of_mach_kt(mach_of_impact_ratio(qc / pressure_pa(alt_ft)), alt_ft)
}

/// Calibrated airspeed of a true airspeed at `alt_ft`, kt.
pub fn cas_of_tas_kt(tas_kt: f64, alt_ft: f64) -> f64 {
    let qc = pressure_pa(alt_ft) * impact_ratio(mach_of_tas(tas_kt, alt_ft));
    mach_of_impact_ratio(qc / P0_PA) * speed_of_sound_kt(0.0)
}

/// Which way a spoken speed is rounded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rounding {
    Nearest,
    /// A speed that must be reached at least.
    Up,
    /// A speed that must not be exceeded.
    Down,
}

/// How a speed order is spoken at a level: a Mach number (two decimals) or knots IAS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpokenSpeed {
    Mach(f64),
    IasKt(f64),
}

impl SpokenSpeed {
    /// The speed a controller would give for `tas_kt` at `alt_ft`: Mach to 0.01, IAS to 5 kt.
    pub fn of_tas(tas_kt: f64, alt_ft: f64, rounding: Rounding) -> Self {
        let round = |x: f64, step: f64| {
            // Guard against 0.78 coming back as 0.7800000001 and going a step too far.
            let q = x / step;
            step * match rounding {
                Rounding::Nearest => q.round(),
                Rounding::Up => (q - 1e-9).ceil(),
                Rounding::Down => (q + 1e-9).floor(),
            }
        };
        if alt_ft >= MACH_FROM_FT {
            SpokenSpeed::Mach(round(mach_of_tas(tas_kt, alt_ft), 0.01))
        } else {
            SpokenSpeed::IasKt(round(cas_of_tas_kt(tas_kt, alt_ft), 5.0))
        }
    }

    /// The true airspeed flown at `alt_ft`.
    pub fn tas_kt(self, alt_ft: f64) -> f64 {
        match self {
            SpokenSpeed::Mach(m) => tas_of_mach_kt(m, alt_ft),
            SpokenSpeed::IasKt(cas) => tas_of_cas_kt(cas, alt_ft),
        }
    }

    /// "MACH .78", "MACH 1.02", "280 KNOTS".
    pub fn phrase(self) -> String {
        match self {
            SpokenSpeed::Mach(m) if m < 1.0 => {
                let hundredths = (m * 100.0).round() as i64;
                format!("MACH .{hundredths:02}")
            }
            SpokenSpeed::Mach(m) => format!("MACH {m:.2}"),
            SpokenSpeed::IasKt(cas) => format!("{cas:.0} KNOTS"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_values() {
        // ISO 2533: a0 = 340.294 m/s = 661.47 kt; 295.07 m/s above the tropopause.
        assert!((speed_of_sound_kt(0.0) - 661.47).abs() < 0.05);
        assert!((speed_of_sound_kt(40_000.0) - 573.57).abs() < 0.05);
        // FL350: 218.8 K, 238.4 hPa.
        assert!((temperature_k(35_000.0) - 218.81).abs() < 0.01);
        assert!((pressure_pa(35_000.0) - 23_842.0).abs() < 20.0);
        // M0.82 at FL350 is 472.7 kt TAS; CAS = TAS at sea level.
        assert!((tas_of_mach_kt(0.82, 35_000.0) - 472.7).abs() < 0.2);
        assert!((tas_of_cas_kt(250.0, 0.0) - 250.0).abs() < 1e-9);
        // 300 kt CAS at FL250 is about 432 kt TAS (flight-computer tables: 431-433).
        assert!((tas_of_cas_kt(300.0, 25_000.0) - 432.0).abs() < 2.0);
    }

    #[test]
    fn conversions_round_trip() {
        for alt in [0.0, 10_000.0, 24_500.0, 35_000.0, 41_000.0] {
            for tas in [200.0, 350.0, 480.0] {
                let back = tas_of_cas_kt(cas_of_tas_kt(tas, alt), alt);
                assert!((back - tas).abs() < 1e-6, "{alt} {tas} {back}");
                let m = mach_of_tas(tas, alt);
                assert!((tas_of_mach_kt(m, alt) - tas).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn speeds_are_spoken_as_controllers_give_them() {
        let m = SpokenSpeed::of_tas(450.0, 35_000.0, Rounding::Nearest);
        assert_eq!(m, SpokenSpeed::Mach(0.78));
        assert_eq!(m.phrase(), "MACH .78");
        assert_eq!(
            SpokenSpeed::of_tas(450.0, 35_000.0, Rounding::Up).phrase(),
            "MACH .79"
        );
        // Exactly a step: not pushed to the next one.
        let exact = tas_of_mach_kt(0.78, 35_000.0);
        assert_eq!(
            SpokenSpeed::of_tas(exact, 35_000.0, Rounding::Up),
            SpokenSpeed::Mach(0.78)
        );
        assert_eq!(
            SpokenSpeed::of_tas(exact, 35_000.0, Rounding::Down),
            SpokenSpeed::Mach(0.78)
        );
        let ias = SpokenSpeed::of_tas(400.0, 20_000.0, Rounding::Nearest);
        assert!(matches!(ias, SpokenSpeed::IasKt(k) if k % 5.0 == 0.0));
        assert!(ias.phrase().ends_with(" KNOTS"));
        assert!((ias.tas_kt(20_000.0) - 400.0).abs() < 4.0);
    }
}
