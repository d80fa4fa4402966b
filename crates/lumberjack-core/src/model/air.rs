//! The air an aircraft flies in and the way it is going: the wind (uniform or by layers), the
//! wind triangle between heading, true airspeed and ground track, the vertical profile of a
//! climbing or descending aircraft, and the points of its route. Pure arithmetic on validated
//! numbers: the checks of the request's fields live in `model`.
//!
//! Conventions: a wind is given meteorologically, `from_deg` (true) and `speed_kt`; as a
//! vector it is the motion of the air mass, pointing *towards* `from_deg + 180`, in kt (east,
//! north). Kinematics run in the air mass: an aircraft holding a heading moves along it at
//! its true airspeed, and the wind is added; over the ground that is a straight line of the
//! local plane when the speed is constant.

use crate::geometry::{self, Direction, PointNm, VectorNm};
use nalgebra::Unit;

/// One wind layer: applies from `base_ft` up to the next layer's base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindLayer {
    pub base_ft: f64,
    pub from_deg: f64,
    pub speed_kt: f64,
}

impl WindLayer {
    /// The air mass's motion, kt (east, north).
    pub fn vector_kt(&self) -> VectorNm {
        -geometry::direction_of_heading(self.from_deg).into_inner() * self.speed_kt
    }
}

/// The wind over the conflict: layers sorted by base; below the lowest base the lowest layer
/// applies, so a single layer is a uniform wind. No layer at all is still air.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Wind {
    layers: Vec<WindLayer>,
}

impl Wind {
    /// Still air.
    pub fn calm() -> Self {
        Self::default()
    }

    /// `layers` must have distinct bases (the model's validation ensures it); they are sorted here.
    pub fn from_layers(mut layers: Vec<WindLayer>) -> Self {
        layers.sort_by(|a, b| a.base_ft.total_cmp(&b.base_ft));
        Self { layers }
    }

    pub fn layers(&self) -> &[WindLayer] {
        &self.layers
    }

    pub fn is_calm(&self) -> bool {
        self.layers.iter().all(|l| l.speed_kt == 0.0)
    }

    /// The wind at `alt_ft`, kt: that of the highest layer whose base is at or below it.
    pub fn at_kt(&self, alt_ft: f64) -> VectorNm {
        let k = self.layers.partition_point(|l| l.base_ft <= alt_ft);
        self.layers
            .get(k.saturating_sub(1))
            .map_or(VectorNm::zeros(), WindLayer::vector_kt)
    }

    /// The layer bases strictly between two altitudes: where a climb or descent changes wind.
    pub fn bases_between(&self, a_ft: f64, b_ft: f64) -> impl Iterator<Item = f64> + '_ {
        let (lo, hi) = (a_ft.min(b_ft), a_ft.max(b_ft));
        // The lowest layer also applies below its base: its base changes nothing.
        self.layers
            .iter()
            .skip(1)
            .map(|l| l.base_ft)
            .filter(move |&b| b > lo && b < hi)
    }
}

/// The heading to fly at `tas_kt` in `wind_kt` so that the ground track is `track`, and the
/// ground speed; `None` when the crosswind is at least the airspeed, or the wind is so strong
/// that the aircraft would move backwards along the track.
pub fn heading_for_track(
    track: Direction,
    tas_kt: f64,
    wind_kt: VectorNm,
) -> Option<(Direction, f64)> {
    let u = track.into_inner();
    let n = VectorNm::new(-u.y, u.x);
    let cross = wind_kt.dot(&n);
    if cross.abs() >= tas_kt {
        return None;
    }
    // The air velocity cancels the crosswind and carries the rest along the track.
    let along_air = (tas_kt * tas_kt - cross * cross).sqrt();
    let gs_kt = along_air + wind_kt.dot(&u);
    if gs_kt <= 0.0 {
        return None;
    }
    let air = u * along_air - n * cross;
    Some((Unit::new_normalize(air), gs_kt))
}

/// Ground velocity of an aircraft holding `heading` at `tas_kt` in `wind_kt`, kt.
pub fn ground_velocity_kt(heading: Direction, tas_kt: f64, wind_kt: VectorNm) -> VectorNm {
    heading.into_inner() * tas_kt + wind_kt
}

/// Climb or descent rate below which an aircraft counts as level, ft/min: ADS-B's vertical
/// rate comes in 64 ft/min steps and wanders by a step or two in level flight.
pub const LEVEL_RATE_FPM: f64 = 300.0;

/// The rate an aircraft cleared to another level uses when the request gives none, ft/min:
/// the usual en-route figures (a jet's climb near its cruise levels, a standard descent).
/// Vertical orders take their rates per type from the performance data instead.
pub const STANDARD_CLIMB_FPM: f64 = 1500.0;
pub const STANDARD_DESCENT_FPM: f64 = 2000.0;

/// Breaks of a vertical profile closer than this are one, seconds.
pub const BREAK_EPS_S: f64 = 1e-9;

/// The vertical profile: from `altitude_ft` at `t = 0`, at `rate_fpm` until `cleared_ft`, then
/// level. A level aircraft has a zero rate and its own level as cleared level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertical {
    pub altitude_ft: f64,
    pub rate_fpm: f64,
    pub cleared_ft: f64,
}

impl Vertical {
    pub fn level(altitude_ft: f64) -> Self {
        Self {
            altitude_ft,
            rate_fpm: 0.0,
            cleared_ft: altitude_ft,
        }
    }

    pub fn is_level(&self) -> bool {
        self.rate_fpm == 0.0
    }

    /// When the aircraft reaches its cleared level (0 when level).
    pub fn level_off_s(&self) -> f64 {
        if self.rate_fpm == 0.0 {
            0.0
        } else {
            (self.cleared_ft - self.altitude_ft) / self.rate_fpm * 60.0
        }
    }

    /// Altitude at `t_s`: level from within [`BREAK_EPS_S`] of the level-off on, as
    /// [`Vertical::next_break_after_s`] has it.
    pub fn altitude_at_ft(&self, t_s: f64) -> f64 {
        if t_s + BREAK_EPS_S >= self.level_off_s() {
            self.cleared_ft
        } else {
            self.altitude_ft + self.rate_fpm * t_s / 60.0
        }
    }

    /// Rate at `t_s`, ft/min (0 once level).
    pub fn rate_at_fpm(&self, t_s: f64) -> f64 {
        if t_s + BREAK_EPS_S >= self.level_off_s() {
            0.0
        } else {
            self.rate_fpm
        }
    }

    /// The lowest and highest levels flown.
    pub fn band_ft(&self) -> (f64, f64) {
        (
            self.altitude_ft.min(self.cleared_ft),
            self.altitude_ft.max(self.cleared_ft),
        )
    }

    /// The first time after `t_s` at which the motion changes vertically or changes wind
    /// (a layer base crossed, the level-off); `INFINITY` when none: the next of
    /// [`Vertical::breaks_s`], without building them. A break within [`BREAK_EPS_S`] of
    /// `t_s` is the one at `t_s`: a profile started at a later time reads its breaks back
    /// through a subtraction that may round below them.
    pub fn next_break_after_s(&self, wind: &Wind, t_s: f64) -> f64 {
        if self.is_level() {
            return f64::INFINITY;
        }
        let after = t_s + BREAK_EPS_S;
        let off = self.level_off_s();
        let mut next = if off > after { off } else { f64::INFINITY };
        for b in wind.bases_between(self.altitude_ft, self.cleared_ft) {
            let t = (b - self.altitude_ft) / self.rate_fpm * 60.0;
            if t > 0.0 && t > after && t < next {
                next = t;
            }
        }
        next
    }

    /// The times at which the motion changes vertically or changes wind: the layer bases
    /// crossed, then the level-off; sorted, all positive.
    pub fn breaks_s(&self, wind: &Wind) -> Vec<f64> {
        if self.is_level() {
            return Vec::new();
        }
        let mut out: Vec<f64> = wind
            .bases_between(self.altitude_ft, self.cleared_ft)
            .map(|b| (b - self.altitude_ft) / self.rate_fpm * 60.0)
            .filter(|t| *t > 0.0)
            .collect();
        out.push(self.level_off_s());
        out.sort_by(f64::total_cmp);
        out.dedup();
        out
    }
}

/// A point the aircraft's navigation flies to: a route point or the exit.
#[derive(Debug, Clone, PartialEq)]
pub struct Waypoint {
    pub name: Option<String>,
    pub point: PointNm,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::direction_of_heading;
    use proptest::prelude::*;

    #[test]
    fn a_wind_from_the_west_blows_east() {
        let w = WindLayer {
            base_ft: 0.0,
            from_deg: 270.0,
            speed_kt: 50.0,
        };
        let v = w.vector_kt();
        assert!((v.x - 50.0).abs() < 1e-9 && v.y.abs() < 1e-9, "{v:?}");
    }

    #[test]
    fn layers_apply_from_their_base_up() {
        let layer = |base_ft, speed_kt| WindLayer {
            base_ft,
            from_deg: 0.0,
            speed_kt,
        };
        let w = Wind::from_layers(vec![layer(30_000.0, 80.0), layer(0.0, 20.0)]);
        assert!((w.at_kt(10_000.0).norm() - 20.0).abs() < 1e-9);
        assert!((w.at_kt(-1_000.0).norm() - 20.0).abs() < 1e-9);
        assert!((w.at_kt(30_000.0).norm() - 80.0).abs() < 1e-9);
        assert_eq!(
            w.bases_between(35_000.0, 25_000.0).collect::<Vec<_>>(),
            [30_000.0]
        );
        assert_eq!(w.bases_between(-500.0, 100.0).count(), 0);
    }

    #[test]
    fn a_climb_breaks_at_layer_bases_and_levels_off() {
        let w = Wind::from_layers(vec![
            WindLayer {
                base_ft: 0.0,
                from_deg: 0.0,
                speed_kt: 10.0,
            },
            WindLayer {
                base_ft: 34_000.0,
                from_deg: 0.0,
                speed_kt: 60.0,
            },
        ]);
        let v = Vertical {
            altitude_ft: 33_000.0,
            rate_fpm: 1_000.0,
            cleared_ft: 35_000.0,
        };
        assert_eq!(v.breaks_s(&w), [60.0, 120.0]);
        assert_eq!(v.altitude_at_ft(30.0), 33_500.0);
        assert_eq!(v.altitude_at_ft(500.0), 35_000.0);
        assert_eq!(v.rate_at_fpm(500.0), 0.0);
    }

    proptest! {
        /// The wind triangle: the heading found flies the track at the ground speed found.
        #[test]
        fn heading_for_track_flies_the_track(
            track_deg in 0.0..360.0f64,
            tas_kt in 100.0..520.0f64,
            from_deg in 0.0..360.0f64,
            wind_kt in 0.0..250.0f64,
        ) {
            let wind = WindLayer { base_ft: 0.0, from_deg, speed_kt: wind_kt }.vector_kt();
            let track = direction_of_heading(track_deg);
            match heading_for_track(track, tas_kt, wind) {
                Some((heading, gs_kt)) => {
                    let g = ground_velocity_kt(heading, tas_kt, wind);
                    prop_assert!((g - track.into_inner() * gs_kt).norm() < 1e-6);
                    prop_assert!(gs_kt > 0.0);
                }
                None => {
                    let n = VectorNm::new(-track.y, track.x);
                    let cross = wind.dot(&n).abs();
                    let along = (tas_kt * tas_kt - cross * cross).max(0.0).sqrt();
                    prop_assert!(cross >= tas_kt || along + wind.dot(&track) <= 0.0);
                }
            }
        }
    }
}
