//! The checks of how an aircraft is moving (speeds, track, route, climb or descent) and of the
//! wind, and the flight-time estimates validation needs. Only the physically impossible is
//! refused; a real aircraft's real state is taken as it is, with a warning where the request
//! contradicts itself.

use super::air::{self, Vertical, Waypoint, Wind, WindLayer};
use super::{
    Aircraft, AircraftSpec, Checker, ModelError, ModelWarning, MotionSpec, Performance, ToPlane,
    WindSpec, WindSpecs, GROUND_SPEED_TOLERANCE_KT, MAX_ALTITUDE_FT, MAX_FIX_NAME_LEN,
    MAX_RAW_NAME_CHARS, MAX_ROUTE_POINTS, MAX_TAS_KT, MAX_VERTICAL_RATE_FPM, MAX_WIND_KT,
    MAX_WIND_LAYERS, MIN_ALTITUDE_FT, ON_ROUTE_TOLERANCE_DEG, PASSING_NM, RESOLUTION_FRACTION,
};
use crate::geometry::{self, direction_of_heading, Direction, PointNm, VectorNm};
use crate::kinematics;
use nalgebra::Unit;

/// The fastest ground speed accepted, kt: the fastest airspeed in the strongest wind.
const MAX_GROUND_SPEED_KT: f64 = MAX_TAS_KT + MAX_WIND_KT;

/// The aircraft's horizontal state at `t = 0`, resolved from what the request gives.
pub(super) struct AirState {
    pub speed_kt: f64,
    pub heading_deg: f64,
    pub on_heading: bool,
}

impl Checker {
    /// The route points still ahead, then the exit; a first point the aircraft is passing is
    /// dropped with a warning.
    pub(super) fn route(
        &self,
        a: &AircraftSpec,
        start: PointNm,
        plane: &ToPlane,
        warnings: &mut Vec<ModelWarning>,
    ) -> Result<Vec<Waypoint>, ModelError> {
        let m = &a.motion;
        if m.route.len() > MAX_ROUTE_POINTS {
            return Err(self.err(
                "route",
                format!("has {} points; at most {MAX_ROUTE_POINTS}", m.route.len()),
            ));
        }
        let mut out: Vec<Waypoint> = Vec::with_capacity(m.route.len() + 1);
        for (k, w) in m.route.iter().enumerate() {
            let field = format!("route/{k}");
            let point = plane.point(w.position, self, &field)?;
            let name = self.fix_name(&format!("{field}/name"), w.name.as_deref())?;
            out.push(Waypoint { name, point });
        }
        let exit = plane.point(a.exit, self, "exit")?;
        let name = self.fix_name("exit/name", m.exit_name.as_deref())?;
        out.push(Waypoint { name, point: exit });
        for k in 1..out.len() {
            if (out[k].point - out[k - 1].point).norm() < 0.01 {
                let field = if k == out.len() - 1 {
                    "exit".to_string()
                } else {
                    format!("route/{k}")
                };
                return Err(self.err(field, "repeats the point before it"));
            }
        }
        let dist_exit = (exit - start).norm();
        if dist_exit < 1.0 {
            return Err(self.err(
                "exit",
                format!("is {dist_exit:.3} NM from the start; at least 1 NM"),
            ));
        }
        // A point within reach of the turn the navigation is already flying has been passed.
        while out.len() > 1 && (out[0].point - start).norm() < PASSING_NM {
            warnings.push(ModelWarning {
                location: self.location.clone(),
                field: format!("route/{}", m.route.len() + 1 - out.len()),
                message: format!(
                    "is {:.2} NM from the aircraft, which is passing it: the route goes on from the next point",
                    (out[0].point - start).norm()
                ),
            });
            out.remove(0);
        }
        Ok(out)
    }

    /// A fix name: 1 to [`MAX_FIX_NAME_LEN`] letters or digits, upper-cased; `None` stays
    /// unnamed.
    fn fix_name(&self, field: &str, raw: Option<&str>) -> Result<Option<String>, ModelError> {
        let Some(raw) = raw else { return Ok(None) };
        let name = raw.trim();
        if raw.chars().count() > MAX_RAW_NAME_CHARS
            || name.is_empty()
            || name.len() > MAX_FIX_NAME_LEN
            || !name.chars().all(|ch| ch.is_ascii_alphanumeric())
        {
            return Err(self.err(
                field,
                format!("must be 1 to {MAX_FIX_NAME_LEN} letters or digits"),
            ));
        }
        Ok(Some(name.to_ascii_uppercase()))
    }

    /// The vertical profile: a rate needs a cleared level it points to; a cleared level with no
    /// rate is flown at the standard rate; a rate within ADS-B's noise of zero is level.
    pub(super) fn vertical(
        &self,
        m: &MotionSpec,
        altitude_ft: f64,
    ) -> Result<Vertical, ModelError> {
        let rate = match m.vertical_rate_fpm {
            Some(r) => self.range(
                "vertical_rate_fpm",
                r,
                -MAX_VERTICAL_RATE_FPM,
                MAX_VERTICAL_RATE_FPM,
                "ft/min",
            )?,
            None => 0.0,
        };
        let cleared = match m.cleared_level_ft {
            Some(l) => Some(self.range(
                "cleared_level_ft",
                l,
                MIN_ALTITUDE_FT,
                MAX_ALTITUDE_FT,
                "ft",
            )?),
            None => None,
        };
        let moving = rate.abs() >= air::LEVEL_RATE_FPM;
        let Some(cleared_ft) = cleared else {
            if moving {
                return Err(self.err(
                    "cleared_level_ft",
                    format!("is required with a vertical rate of {rate} ft/min: where does the aircraft level off?"),
                ));
            }
            return Ok(Vertical::level(altitude_ft));
        };
        let to_go_ft = cleared_ft - altitude_ft;
        if to_go_ft.abs() < 1.0 {
            if moving {
                return Err(self.err(
                    "vertical_rate_fpm",
                    format!(
                        "{rate} ft/min, but the aircraft is at its cleared level {cleared_ft} ft"
                    ),
                ));
            }
            return Ok(Vertical::level(altitude_ft));
        }
        let rate_fpm = if !moving {
            if to_go_ft > 0.0 {
                air::STANDARD_CLIMB_FPM
            } else {
                -air::STANDARD_DESCENT_FPM
            }
        } else if rate.signum() != to_go_ft.signum() {
            return Err(self.err(
                "vertical_rate_fpm",
                format!("{rate} ft/min points away from the cleared level {cleared_ft} ft (the aircraft is at {altitude_ft} ft)"),
            ));
        } else {
            rate
        };
        Ok(Vertical {
            altitude_ft,
            rate_fpm,
            cleared_ft,
        })
    }

    /// True airspeed, heading and whether the aircraft is on a heading, from the speeds and
    /// track given, the course to the next point and the wind at the aircraft's level.
    pub(super) fn air_state(
        &self,
        a: &AircraftSpec,
        course: VectorNm,
        wind_kt: VectorNm,
        warnings: &mut Vec<ModelWarning>,
    ) -> Result<AirState, ModelError> {
        let m = &a.motion;
        let course_deg = geometry::heading_deg_of(&course);
        let (track, on_heading) = match m.track_deg {
            Some(t) => {
                let t = self.range("track_deg", t, 0.0, 360.0, "degrees")?;
                let off = geometry::normalise_heading_deg(t - course_deg + 180.0) - 180.0;
                if off.abs() <= ON_ROUTE_TOLERANCE_DEG {
                    (Unit::new_normalize(course), false)
                } else {
                    (direction_of_heading(t), true)
                }
            }
            None => (Unit::new_normalize(course), false),
        };
        let ground = match m.ground_speed_kt {
            Some(g) => {
                self.finite("ground_speed_kt", g)?;
                if g <= 0.0 || g > MAX_GROUND_SPEED_KT {
                    return Err(self.err(
                        "ground_speed_kt",
                        format!("{g} kt is outside (0, {MAX_GROUND_SPEED_KT}] kt"),
                    ));
                }
                Some(g)
            }
            None => None,
        };
        let (speed_kt, heading) = match (a.speed_kt, ground) {
            (Some(tas), _) => {
                let tas = self.airspeed("speed_kt", tas)?;
                let Some((heading, gs)) = air::heading_for_track(track, tas, wind_kt) else {
                    return Err(self.err(
                        "speed_kt",
                        format!(
                            "{tas} kt cannot hold the track against a wind of {:.0} kt",
                            wind_kt.norm()
                        ),
                    ));
                };
                if let Some(g) = ground {
                    if (g - gs).abs() > GROUND_SPEED_TOLERANCE_KT {
                        warnings.push(ModelWarning {
                            location: self.location.clone(),
                            field: "ground_speed_kt".into(),
                            message: format!(
                                "{g} kt disagrees with speed_kt and the wind, which give {gs:.0} kt: speed_kt is used"
                            ),
                        });
                    }
                }
                (tas, heading)
            }
            (None, Some(g)) => {
                let air_kt = track.into_inner() * g - wind_kt;
                let tas = self.airspeed("ground_speed_kt", air_kt.norm())?;
                (tas, Unit::new_normalize(air_kt))
            }
            (None, None) => {
                return Err(self.err(
                    "speed_kt",
                    "is required (the true airspeed), unless ground_speed_kt is given",
                ))
            }
        };
        Ok(AirState {
            speed_kt,
            heading_deg: geometry::heading_deg_of(&heading),
            on_heading,
        })
    }

    /// The wind layers: speeds and directions in range, and distinct bases when there are
    /// several.
    pub(super) fn wind(&self, spec: Option<&WindSpecs>) -> Result<Wind, ModelError> {
        let layers = match spec {
            None => return Ok(Wind::calm()),
            Some(WindSpecs::Uniform(w)) => vec![self.wind_layer("wind", w, false)?],
            Some(WindSpecs::Layers(list)) => {
                if list.is_empty() || list.len() > MAX_WIND_LAYERS {
                    return Err(self.err(
                        "wind",
                        format!(
                            "must hold 1 to {MAX_WIND_LAYERS} layers, got {}",
                            list.len()
                        ),
                    ));
                }
                let mut out: Vec<WindLayer> = Vec::with_capacity(list.len());
                for (k, w) in list.iter().enumerate() {
                    let field = format!("wind/{k}");
                    let layer = self.wind_layer(&field, w, list.len() > 1)?;
                    if let Some(j) = out.iter().position(|o| o.base_ft == layer.base_ft) {
                        return Err(self.err(
                            format!("{field}/base_ft"),
                            format!("repeats the base of layer {j}"),
                        ));
                    }
                    out.push(layer);
                }
                out
            }
        };
        Ok(Wind::from_layers(layers))
    }

    fn wind_layer(
        &self,
        field: &str,
        w: &WindSpec,
        needs_base: bool,
    ) -> Result<WindLayer, ModelError> {
        let from_deg = self.range(
            &format!("{field}/from_deg"),
            w.from_deg,
            0.0,
            360.0,
            "degrees",
        )?;
        let speed_kt = self.range(
            &format!("{field}/speed_kt"),
            w.speed_kt,
            0.0,
            MAX_WIND_KT,
            "kt",
        )?;
        let base_ft = match w.base_ft {
            Some(b) => self.range(
                &format!("{field}/base_ft"),
                b,
                MIN_ALTITUDE_FT,
                MAX_ALTITUDE_FT,
                "ft",
            )?,
            None if needs_base => {
                return Err(self.err(
                    format!("{field}/base_ft"),
                    "is required when the wind has several layers",
                ))
            }
            None => MIN_ALTITUDE_FT,
        };
        Ok(WindLayer {
            base_ft,
            from_deg,
            speed_kt,
        })
    }
}

/// Ground speed along `course` at `tas_kt` in `wind_kt`; the airspeed itself when the wind is
/// too strong to hold the course (validation refuses that at the start; later legs only
/// need an estimate).
fn ground_speed_kt(course: VectorNm, tas_kt: f64, wind_kt: VectorNm) -> f64 {
    if course.norm() < 1e-9 {
        return tas_kt;
    }
    air::heading_for_track(Unit::new_normalize(course), tas_kt, wind_kt)
        .map_or(tas_kt, |(_, gs)| gs)
}

/// Flight time from `from` along the points, at `speed_kt` changing to `exit_speed_kt`, in the
/// wind at the current level: the distance is converted to air distance leg by leg, then
/// flown with the speed change.
pub(super) fn route_time_s(
    from: PointNm,
    route: &[Waypoint],
    speed_kt: f64,
    exit_speed_kt: f64,
    perf: &Performance,
    wind_kt: VectorNm,
) -> f64 {
    let mut air_nm = 0.0;
    let mut at = from;
    for w in route {
        let leg = w.point - at;
        air_nm += leg.norm() * speed_kt / ground_speed_kt(leg, speed_kt, wind_kt);
        at = w.point;
    }
    kinematics::time_to_cover_s(
        air_nm,
        speed_kt,
        exit_speed_kt,
        perf.accel_kt_per_s,
        perf.decel_kt_per_s,
    )
}

/// Flight time of the nominal trajectory: the route's, or for an aircraft on a heading, the
/// heading held through the resolution period, then the route from the next point on.
pub(super) fn nominal_time_s(ac: &Aircraft, wind_kt: VectorNm) -> f64 {
    if !ac.on_heading {
        return ac.route_time_s;
    }
    let hold_s = RESOLUTION_FRACTION * ac.route_time_s;
    let heading: Direction = direction_of_heading(ac.heading_deg);
    let ground = air::ground_velocity_kt(heading, ac.speed_kt, wind_kt);
    let held = ac.start + ground * hold_s / 3600.0;
    hold_s
        + route_time_s(
            held,
            &ac.route,
            ac.speed_kt,
            ac.exit_speed_kt,
            &ac.perf,
            wind_kt,
        )
}
