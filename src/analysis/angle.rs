//! Angle helpers shared by the analyses: wrapping and smallest angular distance.

use std::f64::consts::{PI, TAU};

/// Wraps an angle to (−π, π].
///
/// `x − 2π·k` with the integer `k` that lands in (−π, π]; non-finite input
/// comes back non-finite.
pub fn wrap_angle(x: f64) -> f64 {
    let r = x.rem_euclid(TAU);
    // rem_euclid gives [0, 2π); fold the upper half down, keeping +π itself.
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// Signed smallest angular difference `a − b`, in (−π, π].
///
/// The paper (Section 4.1, after Eq. 27) takes angle differences as the
/// smallest angular distance, so `θ` and `θ + 2π` do not differ.
pub fn angle_difference(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// Distance on a circle of circumference `period`: `min(|Δ| mod P, P − |Δ| mod P)`.
pub(crate) fn periodic_distance(a: f64, b: f64, period: f64) -> f64 {
    let d = (a - b).abs().rem_euclid(period);
    d.min(period - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_lands_in_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(TAU + 0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-12);
        for k in -50..50 {
            let w = wrap_angle(0.37 * f64::from(k));
            assert!(w > -PI && w <= PI);
        }
    }

    #[test]
    fn differences_ignore_whole_turns() {
        assert!(angle_difference(1.0 + TAU, 1.0).abs() < 1e-12);
        assert!((angle_difference(PI - 0.1, -PI + 0.1) + 0.2).abs() < 1e-12);
        assert!((periodic_distance(0.1, TAU - 0.1, TAU) - 0.2).abs() < 1e-12);
    }
}
