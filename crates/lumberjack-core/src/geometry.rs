//! Plane geometry in nautical miles: points, vectors and directions (nalgebra types), headings,
//! the local projection to and from WGS84, and the segment/polygon tests used for forbidden
//! zones.
//!
//! Conventions: `x` points east, `y` north, both in NM; headings are the plane's, in degrees,
//! 0 = `+y`, clockwise: true north only at the projection's centre (the shell converts with
//! [`LocalProjection::true_from_plane_deg`] for lat/lon requests). Headings stay in degrees rather than as `Rotation2`/`UnitComplex`:
//! orders are spoken in whole degrees, turns are added to headings exactly in degrees, and a
//! direction is derived from a heading once per leg, so a chain of rotations would only add
//! rounding to the heading a controller reads out. The aliases below carry the unit that
//! nalgebra's `x`/`y` field names cannot; altitude is kept apart (in feet) until the vertical
//! manoeuvres need `Point3`. Pure arithmetic: this module may not touch anything but numbers.

use nalgebra::{Point2, Unit, Vector2};

/// A point of the local plane: `x` NM east and `y` NM north of the projection's centre.
pub type PointNm = Point2<f64>;

/// A displacement in the local plane, in NM (east, north).
pub type VectorNm = Vector2<f64>;

/// A unit direction in the local plane (east, north components, no unit).
pub type Direction = Unit<Vector2<f64>>;

/// Unit direction of a true heading.
pub fn direction_of_heading(heading_deg: f64) -> Direction {
    let (s, c) = heading_deg.to_radians().sin_cos();
    // sin^2 + cos^2 = 1 up to rounding: renormalising would only move the last bit.
    Unit::new_unchecked(Vector2::new(s, c))
}

/// True heading of a displacement or direction, in [0, 360).
pub fn heading_deg_of(v: &VectorNm) -> f64 {
    let h = v.x.atan2(v.y).to_degrees();
    if h < 0.0 {
        h + 360.0
    } else if h >= 360.0 {
        h - 360.0
    } else {
        h
    }
}

/// Normalises a heading to [0, 360).
pub fn normalise_heading_deg(heading_deg: f64) -> f64 {
    let h = heading_deg.rem_euclid(360.0);
    if h >= 360.0 {
        0.0
    } else {
        h
    }
}

/// A WGS84 position in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeoPoint {
    pub lat_deg: f64,
    pub lon_deg: f64,
}

/// Mean Earth radius in NM (6371.0088 km / 1.852).
const EARTH_RADIUS_NM: f64 = 3440.0695;

/// Azimuthal equidistant projection around a conflict's centre.
///
/// Why this one: distances and bearings from the centre are exact, and over the few hundred
/// NM of an en-route conflict the distortion between two aircraft stays far below the
/// separation margins (under 0.1 % at 200 NM). The inverse is exact up to rounding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalProjection {
    centre: GeoPoint,
    sin_lat0: f64,
    cos_lat0: f64,
}

impl LocalProjection {
    pub fn new(centre: GeoPoint) -> Self {
        let (sin_lat0, cos_lat0) = centre.lat_deg.to_radians().sin_cos();
        Self {
            centre,
            sin_lat0,
            cos_lat0,
        }
    }

    pub fn centre(&self) -> GeoPoint {
        self.centre
    }

    /// The centre of a set of points: midpoint of the latitude and longitude ranges.
    pub fn around(points: &[GeoPoint]) -> Option<Self> {
        let first = points.first()?;
        let (mut lat_lo, mut lat_hi) = (first.lat_deg, first.lat_deg);
        let (mut lon_lo, mut lon_hi) = (first.lon_deg, first.lon_deg);
        for p in points {
            lat_lo = lat_lo.min(p.lat_deg);
            lat_hi = lat_hi.max(p.lat_deg);
            lon_lo = lon_lo.min(p.lon_deg);
            lon_hi = lon_hi.max(p.lon_deg);
        }
        Some(Self::new(GeoPoint {
            lat_deg: 0.5 * (lat_lo + lat_hi),
            lon_deg: 0.5 * (lon_lo + lon_hi),
        }))
    }

    pub fn to_plane(&self, p: GeoPoint) -> PointNm {
        let lat = p.lat_deg.to_radians();
        let dlon = (p.lon_deg - self.centre.lon_deg).to_radians();
        let (sin_lat, cos_lat) = lat.sin_cos();
        let (sin_dlon, cos_dlon) = dlon.sin_cos();
        let cos_c = (self.sin_lat0 * sin_lat + self.cos_lat0 * cos_lat * cos_dlon).clamp(-1.0, 1.0);
        let c = cos_c.acos();
        let k = if c.abs() < 1e-12 { 1.0 } else { c / c.sin() };
        PointNm::new(
            EARTH_RADIUS_NM * k * cos_lat * sin_dlon,
            EARTH_RADIUS_NM * k * (self.cos_lat0 * sin_lat - self.sin_lat0 * cos_lat * cos_dlon),
        )
    }

    pub fn to_geo(&self, p: PointNm) -> GeoPoint {
        let rho = p.coords.norm();
        if rho < 1e-12 {
            return self.centre;
        }
        let c = rho / EARTH_RADIUS_NM;
        let (sin_c, cos_c) = c.sin_cos();
        let lat = (cos_c * self.sin_lat0 + p.y * sin_c * self.cos_lat0 / rho)
            .clamp(-1.0, 1.0)
            .asin();
        let lon = self.centre.lon_deg.to_radians()
            + (p.x * sin_c).atan2(rho * self.cos_lat0 * cos_c - p.y * self.sin_lat0 * sin_c);
        let mut lon_deg = lon.to_degrees();
        if lon_deg > 180.0 {
            lon_deg -= 360.0;
        } else if lon_deg < -180.0 {
            lon_deg += 360.0;
        }
        GeoPoint {
            lat_deg: lat.to_degrees(),
            lon_deg,
        }
    }
}

/// Directions at a point of the plane against true north there. The plane's `+y` is true
/// north only at the projection's centre and along its meridian: elsewhere the meridians
/// converge (0.8 degrees at 41 NM east of a centre at 47N), so a plane heading is not the
/// true heading a controller gives. The projection is not conformal either (its scale across
/// the radial lines is `c / sin c`, `c` the angular distance to the centre), so a direction
/// is mapped through the projection's local frame rather than only rotated.
impl LocalProjection {
    /// The true heading, degrees in [0, 360), of the direction `plane_deg` (a heading of the
    /// plane: 0 = `+y`, clockwise) at plane point `p`.
    pub fn true_from_plane_deg(&self, p: PointNm, plane_deg: f64) -> f64 {
        match self.local_frame(p) {
            None => normalise_heading_deg(plane_deg),
            Some(f) => {
                let delta = (plane_deg - f.radial_plane_deg).to_radians();
                let (across, along) = delta.sin_cos();
                let turned = (across * f.across_scale).atan2(along).to_degrees();
                normalise_heading_deg(f.radial_true_deg + turned)
            }
        }
    }

    /// The inverse of [`LocalProjection::true_from_plane_deg`]: the plane heading at `p` of
    /// the true heading `true_deg`.
    pub fn plane_from_true_deg(&self, p: PointNm, true_deg: f64) -> f64 {
        match self.local_frame(p) {
            None => normalise_heading_deg(true_deg),
            Some(f) => {
                let delta = (true_deg - f.radial_true_deg).to_radians();
                let (across, along) = delta.sin_cos();
                let turned = (across / f.across_scale).atan2(along).to_degrees();
                normalise_heading_deg(f.radial_plane_deg + turned)
            }
        }
    }

    /// The radial line through `p` (the great circle from the centre, straight in the plane)
    /// as a plane heading and as a true heading at `p`, and the ratio of ground distance to
    /// plane distance across it; `None` at the centre, where the plane's axes are true.
    fn local_frame(&self, p: PointNm) -> Option<LocalFrame> {
        let rho = p.coords.norm();
        let c = rho / EARTH_RADIUS_NM;
        if c < 1e-9 {
            return None;
        }
        let g = self.to_geo(p);
        let lat = g.lat_deg.to_radians();
        let dlon = (self.centre.lon_deg - g.lon_deg).to_radians();
        let (sin_lat, cos_lat) = lat.sin_cos();
        // The azimuth at `p` of the great circle back to the centre; outwards is opposite.
        let back = (dlon.sin() * self.cos_lat0)
            .atan2(cos_lat * self.sin_lat0 - sin_lat * self.cos_lat0 * dlon.cos());
        Some(LocalFrame {
            radial_plane_deg: heading_deg_of(&p.coords),
            radial_true_deg: back.to_degrees() + 180.0,
            across_scale: c.sin() / c,
        })
    }
}

/// See [`LocalProjection::local_frame`].
#[derive(Debug, Clone, Copy)]
struct LocalFrame {
    radial_plane_deg: f64,
    radial_true_deg: f64,
    across_scale: f64,
}

/// True when the closed segments `a0-a1` and `b0-b1` share a point.
pub fn segments_intersect(a0: PointNm, a1: PointNm, b0: PointNm, b1: PointNm) -> bool {
    // `perp` is the z component of the 3-D cross product: positive when the second vector
    // is to the left of the first.
    let d1 = (a1 - a0).perp(&(b0 - a0));
    let d2 = (a1 - a0).perp(&(b1 - a0));
    let d3 = (b1 - b0).perp(&(a0 - b0));
    let d4 = (b1 - b0).perp(&(a1 - b0));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: PointNm, q: PointNm, r: PointNm, d: f64| {
        d == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(a0, a1, b0, d1) || on(a0, a1, b1, d2) || on(b0, b1, a0, d3) || on(b0, b1, a1, d4)
}

/// Even-odd rule point-in-polygon test (the polygon is implicitly closed).
pub fn point_in_polygon(p: PointNm, polygon: &[PointNm]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    for i in 0..n {
        let a = polygon[i];
        let b = polygon[(i + 1) % n];
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// True when the segment `a-b` enters the polygon (crosses an edge or lies inside it).
pub fn segment_enters_polygon(a: PointNm, b: PointNm, polygon: &[PointNm]) -> bool {
    let n = polygon.len();
    (0..n).any(|i| segments_intersect(a, b, polygon[i], polygon[(i + 1) % n]))
        || point_in_polygon(a, polygon)
}

/// True when two non-adjacent edges of the closed polygon cross.
pub fn polygon_self_intersects(polygon: &[PointNm]) -> bool {
    let n = polygon.len();
    for i in 0..n {
        for j in (i + 1)..n {
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                continue;
            }
            if segments_intersect(
                polygon[i],
                polygon[(i + 1) % n],
                polygon[j],
                polygon[(j + 1) % n],
            ) {
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn headings_follow_the_compass() {
        let heading = |x, y| heading_deg_of(&VectorNm::new(x, y));
        assert!((heading(0.0, 1.0) - 0.0).abs() < 1e-12);
        assert!((heading(1.0, 0.0) - 90.0).abs() < 1e-12);
        assert!((heading(0.0, -1.0) - 180.0).abs() < 1e-12);
        assert!((heading(-1.0, 0.0) - 270.0).abs() < 1e-12);
        let e = direction_of_heading(90.0);
        assert!((e.x - 1.0).abs() < 1e-12 && e.y.abs() < 1e-12);
    }

    #[test]
    fn one_degree_of_latitude_is_sixty_nm() {
        let proj = LocalProjection::new(GeoPoint {
            lat_deg: 45.0,
            lon_deg: 2.0,
        });
        let p = proj.to_plane(GeoPoint {
            lat_deg: 46.0,
            lon_deg: 2.0,
        });
        assert!((p.y - 60.04).abs() < 0.1, "{p:?}");
        assert!(p.x.abs() < 1e-9);
    }

    #[test]
    fn polygon_tests() {
        let square = [
            PointNm::new(0.0, 0.0),
            PointNm::new(10.0, 0.0),
            PointNm::new(10.0, 10.0),
            PointNm::new(0.0, 10.0),
        ];
        assert!(point_in_polygon(PointNm::new(5.0, 5.0), &square));
        assert!(!point_in_polygon(PointNm::new(15.0, 5.0), &square));
        assert!(segment_enters_polygon(
            PointNm::new(-5.0, 5.0),
            PointNm::new(15.0, 5.0),
            &square
        ));
        assert!(!segment_enters_polygon(
            PointNm::new(-5.0, 15.0),
            PointNm::new(15.0, 15.0),
            &square
        ));
        assert!(!polygon_self_intersects(&square));
        let bow = [
            PointNm::new(0.0, 0.0),
            PointNm::new(10.0, 10.0),
            PointNm::new(10.0, 0.0),
            PointNm::new(0.0, 10.0),
        ];
        assert!(polygon_self_intersects(&bow));
    }

    /// The true initial bearing from `a` to `b` on the sphere, degrees.
    fn bearing_deg(a: GeoPoint, b: GeoPoint) -> f64 {
        let (la, lb) = (a.lat_deg.to_radians(), b.lat_deg.to_radians());
        let dlon = (b.lon_deg - a.lon_deg).to_radians();
        let y = dlon.sin() * lb.cos();
        let x = la.cos() * lb.sin() - la.sin() * lb.cos() * dlon.cos();
        normalise_heading_deg(y.atan2(x).to_degrees())
    }

    fn angle_between_deg(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    }

    /// The oracle: two points 2 m apart along the plane direction, either side of the point,
    /// projected back to WGS84, and the azimuth of the great circle between them at their
    /// middle (a central difference: its error is second order in the step); over a dense
    /// grid of centres, points and directions.
    #[test]
    fn plane_headings_convert_to_true_as_the_projection_says() {
        let step_nm = 1e-3;
        let mut worst_deg: f64 = 0.0;
        let mut largest_convergence_deg: f64 = 0.0;
        for lat0 in [-70.0, -47.0, -10.0, 0.0, 23.0, 47.0, 65.0] {
            let proj = LocalProjection::new(GeoPoint {
                lat_deg: lat0,
                lon_deg: 7.5,
            });
            for x in (-6..=6).map(|k| f64::from(k) * 50.0) {
                for y in (-6..=6).map(|k| f64::from(k) * 50.0) {
                    let p = PointNm::new(x, y);
                    for plane_deg in (0..36).map(|k| f64::from(k) * 10.0 + 3.0) {
                        let d = direction_of_heading(plane_deg).into_inner() * (0.5 * step_nm);
                        let (a, b) = (proj.to_geo(p - d), proj.to_geo(p + d));
                        // The great circle's azimuth turns along it: its mean over the two
                        // ends (forward at `a`, backward at `b`) is the one at the middle.
                        let (fwd, bwd) = (bearing_deg(a, b), bearing_deg(b, a) + 180.0);
                        let oracle = fwd + 0.5 * ((bwd - fwd + 540.0).rem_euclid(360.0) - 180.0);
                        let got = proj.true_from_plane_deg(p, plane_deg);
                        worst_deg = worst_deg.max(angle_between_deg(got, oracle));
                        largest_convergence_deg =
                            largest_convergence_deg.max(angle_between_deg(got, plane_deg));
                        let back = proj.plane_from_true_deg(p, got);
                        assert!(
                            angle_between_deg(back, plane_deg) < 1e-9,
                            "{lat0} {p:?} {plane_deg}: back {back}"
                        );
                    }
                }
            }
        }
        assert!(worst_deg < 1e-6, "worst {worst_deg} degrees off the oracle");
        // The conversion matters: far from the centre, many degrees.
        assert!(largest_convergence_deg > 5.0, "{largest_convergence_deg}");
    }

    /// The case of the issue: 41 NM east of a centre at 47N, the meridian through the point
    /// leans west towards the pole, so the plane's north is true 0.7 degrees (the
    /// convergence, `dlon * sin(lat)`); at the centre nothing changes.
    #[test]
    fn the_meridians_converge_away_from_the_centre() {
        let proj = LocalProjection::new(GeoPoint {
            lat_deg: 47.0,
            lon_deg: 2.0,
        });
        let east = PointNm::new(41.0, 0.0);
        let north_true = proj.true_from_plane_deg(east, 0.0);
        assert!((0.7..0.8).contains(&north_true), "{north_true}");
        let west = proj.true_from_plane_deg(PointNm::new(-41.0, 0.0), 0.0);
        assert!((359.2..359.3).contains(&west), "{west}");
        assert_eq!(proj.true_from_plane_deg(PointNm::origin(), 123.0), 123.0);
    }

    proptest! {
        #[test]
        fn projection_round_trips(lat in -70.0f64..70.0, lon in -179.0f64..179.0,
                                  dx in -300.0f64..300.0, dy in -300.0f64..300.0) {
            let proj = LocalProjection::new(GeoPoint { lat_deg: lat, lon_deg: lon });
            let back = proj.to_plane(proj.to_geo(PointNm::new(dx, dy)));
            prop_assert!((back.x - dx).abs() < 1e-6 && (back.y - dy).abs() < 1e-6);
        }

        #[test]
        fn heading_round_trips(h in 0.0f64..359.999) {
            let back = heading_deg_of(&direction_of_heading(h));
            prop_assert!((back - h).abs() < 1e-9);
        }
    }
}
