//! The flight levels an aircraft may be cleared to (issue 13) and the controller's preferences
//! between kinds of orders: which `climb`/`descend` orders the trajectory generation may
//! offer, and what an order costs on top of its fuel. Data and its checks only: the orders
//! themselves are `trajectory`'s.
//!
//! Levels are whole thousands of feet within the request's band. By default they follow the
//! semicircular rule for the aircraft's direction (its course from its position to its
//! exit, true): eastbound (000-179) on the odd thousands up to FL410 and on FL450, FL490 above;
//! westbound on the even thousands up to FL400 and on FL430, FL470, FL510 above. In RVSM
//! airspace (FL290-FL410) that is 2,000 ft steps within one direction. A level is also
//! at most the type's ceiling. The generation offers the levels within a few steps of the
//! aircraft's requested (cleared) level: [`MAX_LEVEL_STEPS`] above and below.

use super::{Checker, ModelError};

/// The band and the rule of the levels that may be ordered, as requested.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelsSpec {
    pub min_ft: f64,
    pub max_ft: f64,
    /// True: only the levels of the semicircular rule for the aircraft's direction.
    pub semicircular: bool,
}

impl Default for LevelsSpec {
    /// The RVSM band, FL290 to FL410, where en-route conflicts are resolved.
    fn default() -> Self {
        Self {
            min_ft: 29_000.0,
            max_ft: 41_000.0,
            semicircular: true,
        }
    }
}

/// The furthest level offered, in levels of the aircraft's rule above or below its requested
/// one: a controller gives one or two levels, not five.
pub const MAX_LEVEL_STEPS: i8 = 2;

/// One level an aircraft may be cleared to: `steps` levels of its rule above (positive) or
/// below its requested level.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelChoice {
    pub steps: i8,
    pub level_ft: f64,
}

/// What each kind of order costs on top of its fuel, kg (of fuel, so that it adds to the
/// fuel cost): a controller's or an ANSP's preference. The default is zero for every kind,
/// fuel alone, so that optima compare with ToulBar2 on the same `.wcsp`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OrderWeights {
    pub turn_kg: f64,
    pub speed_kg: f64,
    pub turn_and_speed_kg: f64,
    pub climb_kg: f64,
    pub descend_kg: f64,
}

/// The largest weight accepted per order, kg: far above any detour's fuel (a 40-degree
/// detour of an A380 burns about 300 kg), so any preference can be said.
pub const MAX_ORDER_WEIGHT_KG: f64 = 10_000.0;

impl OrderWeights {
    pub(super) fn validate(&self, c: &Checker) -> Result<OrderWeights, ModelError> {
        let w = |field: &str, v: f64| {
            c.range(
                &format!("order_weights/{field}"),
                v,
                0.0,
                MAX_ORDER_WEIGHT_KG,
                "kg",
            )
        };
        Ok(OrderWeights {
            turn_kg: w("turn", self.turn_kg)?,
            speed_kg: w("speed", self.speed_kg)?,
            turn_and_speed_kg: w("turn_and_speed", self.turn_and_speed_kg)?,
            climb_kg: w("climb", self.climb_kg)?,
            descend_kg: w("descend", self.descend_kg)?,
        })
    }
}

impl LevelsSpec {
    pub(super) fn validate(&self, c: &Checker) -> Result<LevelsSpec, ModelError> {
        let (lo, hi) = (super::MIN_ALTITUDE_FT, super::MAX_ALTITUDE_FT);
        let min_ft = c.range("levels/min_ft", self.min_ft, lo, hi, "ft")?;
        let max_ft = c.range("levels/max_ft", self.max_ft, lo, hi, "ft")?;
        if min_ft > max_ft {
            return Err(c.err("levels/min_ft", format!("{min_ft} ft is above max_ft")));
        }
        Ok(*self)
    }

    /// The levels `ac` may be cleared to: within the band, at most `ceiling_ft`, of the rule
    /// for its direction when the band is semicircular, other than `requested_ft`, and at most
    /// [`MAX_LEVEL_STEPS`] of them above and below it; nearest first on each side.
    pub fn choices(&self, requested_ft: f64, course_deg: f64, ceiling_ft: f64) -> Vec<LevelChoice> {
        let eastbound = course_deg.rem_euclid(360.0) < 180.0;
        let top_ft = self.max_ft.min(ceiling_ft);
        let allowed = |fl: i32| {
            let ft = f64::from(fl) * 1000.0;
            ft >= self.min_ft
                && ft <= top_ft
                && (ft - requested_ft).abs() >= 500.0
                && (!self.semicircular || semicircular(fl, eastbound))
        };
        let base = (requested_ft / 1000.0).round() as i32;
        let mut out = Vec::new();
        for sign in [1i32, -1] {
            let mut steps = 0i8;
            let mut fl = base;
            // At most 60 thousands of feet either way: the accepted altitude range.
            for _ in 0..64 {
                fl += sign;
                if steps == MAX_LEVEL_STEPS {
                    break;
                }
                if allowed(fl) {
                    steps += 1;
                    out.push(LevelChoice {
                        steps: steps * sign as i8,
                        level_ft: f64::from(fl) * 1000.0,
                    });
                }
            }
        }
        out
    }
}

/// True when level `fl` (thousands of feet) belongs to the semicircular rule's levels for
/// the direction.
pub fn semicircular(fl: i32, eastbound: bool) -> bool {
    if fl <= 41 {
        (fl.rem_euclid(2) == 1) == eastbound
    } else if eastbound {
        (fl - 41) % 4 == 0
    } else {
        (fl - 43) % 4 == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn semicircular_levels_follow_the_direction() {
        let band = LevelsSpec::default();
        // Westbound at FL350 (not its rule's level): FL360, FL380 above, FL340, FL320 below.
        let west = band.choices(35_000.0, 270.0, 41_000.0);
        let got: Vec<(i8, f64)> = west.iter().map(|c| (c.steps, c.level_ft)).collect();
        assert_eq!(
            got,
            [(1, 36_000.0), (2, 38_000.0), (-1, 34_000.0), (-2, 32_000.0)]
        );
        // Eastbound at FL350: 2,000 ft steps, and the ceiling cuts FL390.
        let east = band.choices(35_000.0, 90.0, 38_500.0);
        let got: Vec<(i8, f64)> = east.iter().map(|c| (c.steps, c.level_ft)).collect();
        assert_eq!(got, [(1, 37_000.0), (-1, 33_000.0), (-2, 31_000.0)]);
        // Above FL410, 4,000 ft steps.
        assert!(semicircular(45, true) && semicircular(43, false) && !semicircular(43, true));
    }

    #[test]
    fn any_level_when_not_semicircular() {
        let band = LevelsSpec {
            min_ft: 34_000.0,
            max_ft: 36_000.0,
            semicircular: false,
        };
        let got: Vec<f64> = band
            .choices(35_000.0, 90.0, 41_000.0)
            .iter()
            .map(|c| c.level_ft)
            .collect();
        assert_eq!(got, [36_000.0, 34_000.0]);
    }
}
