//! One-dimensional motion along a straight leg: a speed change at constant acceleration,
//! then constant speed. Shared by validation (is the exit reachable in time?) and by
//! trajectory generation, so that both agree on arrival times. Pure arithmetic.

/// Distance in NM covered in `dt_s` seconds starting at `v0_kt` with acceleration
/// `a_kt_per_s` (signed).
pub fn distance_nm(v0_kt: f64, a_kt_per_s: f64, dt_s: f64) -> f64 {
    (v0_kt * dt_s + 0.5 * a_kt_per_s * dt_s * dt_s) / 3600.0
}

/// Signed acceleration that takes `v0_kt` to `v1_kt` with the given rates.
pub fn rate_towards(v0_kt: f64, v1_kt: f64, accel_kt_per_s: f64, decel_kt_per_s: f64) -> f64 {
    if v1_kt > v0_kt {
        accel_kt_per_s
    } else if v1_kt < v0_kt {
        -decel_kt_per_s
    } else {
        0.0
    }
}

/// Time in seconds to cover `dist_nm` starting at `v0_kt`, changing speed towards `v1_kt` at
/// the given rates, then holding `v1_kt`.
pub fn time_to_cover_s(
    dist_nm: f64,
    v0_kt: f64,
    v1_kt: f64,
    accel_kt_per_s: f64,
    decel_kt_per_s: f64,
) -> f64 {
    let a = rate_towards(v0_kt, v1_kt, accel_kt_per_s, decel_kt_per_s);
    if a == 0.0 {
        return dist_nm * 3600.0 / v0_kt;
    }
    let t_change = (v1_kt - v0_kt) / a;
    let d_change = distance_nm(v0_kt, a, t_change);
    if d_change >= dist_nm {
        time_within_change_s(dist_nm, v0_kt, a)
    } else {
        t_change + (dist_nm - d_change) * 3600.0 / v1_kt
    }
}

/// Time to cover `dist_nm` from `v0_kt` at constant acceleration `a` (speed stays positive
/// over the returned time).
pub fn time_within_change_s(dist_nm: f64, v0_kt: f64, a_kt_per_s: f64) -> f64 {
    // 0.5 a t^2 + v0 t - 3600 d = 0, the stable root form.
    let d = dist_nm * 3600.0;
    if a_kt_per_s == 0.0 {
        return d / v0_kt;
    }
    let disc = (v0_kt * v0_kt + 2.0 * a_kt_per_s * d).max(0.0);
    2.0 * d / (v0_kt + disc.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_speed() {
        assert!((time_to_cover_s(75.0, 450.0, 450.0, 0.7, 0.9) - 600.0).abs() < 1e-9);
    }

    #[test]
    fn change_then_hold_covers_the_distance() {
        let t = time_to_cover_s(50.0, 450.0, 400.0, 0.7, 0.9);
        let t_change = 50.0 / 0.9;
        let d = distance_nm(450.0, -0.9, t_change) + (t - t_change) * 400.0 / 3600.0;
        assert!((d - 50.0).abs() < 1e-9);
        let short = time_to_cover_s(1.0, 450.0, 300.0, 0.7, 0.9);
        assert!((distance_nm(450.0, -0.9, short) - 1.0).abs() < 1e-9);
    }
}
