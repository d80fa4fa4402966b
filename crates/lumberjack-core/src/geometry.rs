//! Plane geometry in nautical miles: vectors, headings, the local projection to and from
//! WGS84, and the segment/polygon tests used for forbidden zones.
//!
//! Conventions: `x_nm` points east, `y_nm` north; headings are true, in degrees, 0 = north,
//! clockwise. Pure arithmetic: this module may not touch anything but `f64`.

use std::ops::{Add, Mul, Sub};

/// A point or displacement in the local plane, in NM.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    pub x_nm: f64,
    pub y_nm: f64,
}

impl Vec2 {
    pub const fn new(x_nm: f64, y_nm: f64) -> Self {
        Self { x_nm, y_nm }
    }

    pub fn dot(self, other: Self) -> f64 {
        self.x_nm * other.x_nm + self.y_nm * other.y_nm
    }

    /// The z component of the 3-D cross product: positive when `other` is to the left.
    pub fn cross(self, other: Self) -> f64 {
        self.x_nm * other.y_nm - self.y_nm * other.x_nm
    }

    pub fn norm(self) -> f64 {
        self.x_nm.hypot(self.y_nm)
    }

    pub fn is_finite(self) -> bool {
        self.x_nm.is_finite() && self.y_nm.is_finite()
    }

    /// Unit vector of a true heading.
    pub fn from_heading_deg(heading_deg: f64) -> Self {
        let (s, c) = heading_deg.to_radians().sin_cos();
        Self::new(s, c)
    }

    /// True heading of this direction, in [0, 360).
    pub fn heading_deg(self) -> f64 {
        let h = self.x_nm.atan2(self.y_nm).to_degrees();
        if h < 0.0 {
            h + 360.0
        } else if h >= 360.0 {
            h - 360.0
        } else {
            h
        }
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x_nm + o.x_nm, self.y_nm + o.y_nm)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x_nm - o.x_nm, self.y_nm - o.y_nm)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x_nm * k, self.y_nm * k)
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

    pub fn to_plane(&self, p: GeoPoint) -> Vec2 {
        let lat = p.lat_deg.to_radians();
        let dlon = (p.lon_deg - self.centre.lon_deg).to_radians();
        let (sin_lat, cos_lat) = lat.sin_cos();
        let (sin_dlon, cos_dlon) = dlon.sin_cos();
        let cos_c = (self.sin_lat0 * sin_lat + self.cos_lat0 * cos_lat * cos_dlon).clamp(-1.0, 1.0);
        let c = cos_c.acos();
        let k = if c.abs() < 1e-12 { 1.0 } else { c / c.sin() };
        Vec2::new(
            EARTH_RADIUS_NM * k * cos_lat * sin_dlon,
            EARTH_RADIUS_NM * k * (self.cos_lat0 * sin_lat - self.sin_lat0 * cos_lat * cos_dlon),
        )
    }

    pub fn to_geo(&self, v: Vec2) -> GeoPoint {
        let rho = v.norm();
        if rho < 1e-12 {
            return self.centre;
        }
        let c = rho / EARTH_RADIUS_NM;
        let (sin_c, cos_c) = c.sin_cos();
        let lat = (cos_c * self.sin_lat0 + v.y_nm * sin_c * self.cos_lat0 / rho)
            .clamp(-1.0, 1.0)
            .asin();
        let lon = self.centre.lon_deg.to_radians()
            + (v.x_nm * sin_c).atan2(rho * self.cos_lat0 * cos_c - v.y_nm * self.sin_lat0 * sin_c);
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

/// True when the closed segments `a0-a1` and `b0-b1` share a point.
pub fn segments_intersect(a0: Vec2, a1: Vec2, b0: Vec2, b1: Vec2) -> bool {
    let d1 = (a1 - a0).cross(b0 - a0);
    let d2 = (a1 - a0).cross(b1 - a0);
    let d3 = (b1 - b0).cross(a0 - b0);
    let d4 = (b1 - b0).cross(a1 - b0);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: Vec2, q: Vec2, r: Vec2, d: f64| {
        d == 0.0
            && r.x_nm >= p.x_nm.min(q.x_nm)
            && r.x_nm <= p.x_nm.max(q.x_nm)
            && r.y_nm >= p.y_nm.min(q.y_nm)
            && r.y_nm <= p.y_nm.max(q.y_nm)
    };
    on(a0, a1, b0, d1) || on(a0, a1, b1, d2) || on(b0, b1, a0, d3) || on(b0, b1, a1, d4)
}

/// Even-odd rule point-in-polygon test (the polygon is implicitly closed).
pub fn point_in_polygon(p: Vec2, polygon: &[Vec2]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    for i in 0..n {
        let a = polygon[i];
        let b = polygon[(i + 1) % n];
        if (a.y_nm > p.y_nm) != (b.y_nm > p.y_nm) {
            let x = a.x_nm + (p.y_nm - a.y_nm) / (b.y_nm - a.y_nm) * (b.x_nm - a.x_nm);
            if p.x_nm < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// True when the segment `a-b` enters the polygon (crosses an edge or lies inside it).
pub fn segment_enters_polygon(a: Vec2, b: Vec2, polygon: &[Vec2]) -> bool {
    let n = polygon.len();
    (0..n).any(|i| segments_intersect(a, b, polygon[i], polygon[(i + 1) % n]))
        || point_in_polygon(a, polygon)
}

/// True when two non-adjacent edges of the closed polygon cross.
pub fn polygon_self_intersects(polygon: &[Vec2]) -> bool {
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
        assert!((Vec2::new(0.0, 1.0).heading_deg() - 0.0).abs() < 1e-12);
        assert!((Vec2::new(1.0, 0.0).heading_deg() - 90.0).abs() < 1e-12);
        assert!((Vec2::new(0.0, -1.0).heading_deg() - 180.0).abs() < 1e-12);
        assert!((Vec2::new(-1.0, 0.0).heading_deg() - 270.0).abs() < 1e-12);
        let e = Vec2::from_heading_deg(90.0);
        assert!((e.x_nm - 1.0).abs() < 1e-12 && e.y_nm.abs() < 1e-12);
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
        assert!((p.y_nm - 60.04).abs() < 0.1, "{p:?}");
        assert!(p.x_nm.abs() < 1e-9);
    }

    #[test]
    fn polygon_tests() {
        let square = [
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(0.0, 10.0),
        ];
        assert!(point_in_polygon(Vec2::new(5.0, 5.0), &square));
        assert!(!point_in_polygon(Vec2::new(15.0, 5.0), &square));
        assert!(segment_enters_polygon(
            Vec2::new(-5.0, 5.0),
            Vec2::new(15.0, 5.0),
            &square
        ));
        assert!(!segment_enters_polygon(
            Vec2::new(-5.0, 15.0),
            Vec2::new(15.0, 15.0),
            &square
        ));
        assert!(!polygon_self_intersects(&square));
        let bow = [
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(0.0, 10.0),
        ];
        assert!(polygon_self_intersects(&bow));
    }

    proptest! {
        #[test]
        fn projection_round_trips(lat in -70.0f64..70.0, lon in -179.0f64..179.0,
                                  dx in -300.0f64..300.0, dy in -300.0f64..300.0) {
            let proj = LocalProjection::new(GeoPoint { lat_deg: lat, lon_deg: lon });
            let back = proj.to_plane(proj.to_geo(Vec2::new(dx, dy)));
            prop_assert!((back.x_nm - dx).abs() < 1e-6 && (back.y_nm - dy).abs() < 1e-6);
        }

        #[test]
        fn heading_round_trips(h in 0.0f64..359.999) {
            let back = Vec2::from_heading_deg(h).heading_deg();
            prop_assert!((back - h).abs() < 1e-9);
        }
    }
}
