//! A one-parameter design sweep: how well the hybrid reproduces the reference
//! as one parameter (a controller gain, the actuator, the split, the forcing)
//! varies, with everything else fixed. The question a test engineer asks
//! before building a rig, asked over a range instead of at one point.
//!
//! Each point runs the cheap per-point analysis of the paper's λ1 sweeps
//! ([`analyse_point`]: leading exponents, section, period detection) for both
//! systems, and adds `err_λ1` (Eq. 31) and the interface error at Ω. The
//! reference does not depend on the interface or the split, so for those
//! parameters it is computed once.

use super::simulate::InitialState;
use super::sweep::{
    analyse_point, par_map, PointFailure, PointOutcome, PointResult, PointSettings,
};
use crate::error::{Error, Result};
use crate::models::interface::InterfaceError;
use crate::models::registry::{short, unknown_parameter};
use crate::models::SplitSystem;
use serde::Serialize;

/// Most points a sweep accepts.
pub const MAX_POINTS: usize = 10_000;

/// One point of a design sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignPoint {
    /// Value of the swept parameter.
    pub value: f64,
    /// Reference pendulum, or why it could not be analysed.
    pub reference: PointOutcome<PointResult>,
    /// Hybrid pendulum, or why it could not be built or analysed (an unstable
    /// interface at this gain, say).
    pub hybrid: PointOutcome<PointResult>,
    /// `err_λ1 = |λ1 − λ̂1| / |λ1|` (Eq. 31), when both ran.
    pub err_lambda1: Option<f64>,
    /// Interface magnitude and phase error at the forcing frequency, when the loop is valid.
    pub interface: Option<InterfaceError>,
}

/// A design sweep: the swept parameter, the base point and the results in order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSweep<M> {
    /// Name of the swept parameter (a registry name of the model).
    pub parameter: String,
    /// The fixed parameters (the swept one at its base value).
    pub base: M,
    /// How each point was analysed.
    pub settings: PointSettings,
    /// Initial state of both systems.
    pub initial: InitialState,
    /// One entry per value, in the order given.
    pub points: Vec<DesignPoint>,
}

/// Sweep `parameter` over `values` from `base`, in parallel on the current
/// rayon pool; results are in input order and do not depend on the thread
/// count. `progress(done, total)` is called after each point.
///
/// # Errors
/// [`Error::InvalidParameter`] for an unknown parameter, an empty or oversized
/// grid, or a value out of its range ([`ParameterSet::validate_ranges`](crate::models::ParameterSet::validate_ranges): the
/// grid is the user's input). An interface that is unstable or too stiff at
/// some values is not an error: those points carry the reason. The reference
/// is analysed once when the registry says it does not depend on `parameter`.
///
/// ```
/// use hybridsim::models::Parameters;
/// use hybridsim::study::design::design_sweep;
/// use hybridsim::study::simulate::InitialState;
/// use hybridsim::analysis::RegimeKind;
/// use hybridsim::study::sweep::PointSettings;
///
/// let base = Parameters { mu_bar: 0.7, ..Parameters::default() };
/// let settings = PointSettings { transient: 100.0, t_end: 600.0, ..PointSettings::default() };
/// let sweep =
///     design_sweep(&base, "k_d", &[0.0, 0.2], &settings, &InitialState::default(), &|_, _| {})
///         .unwrap();
/// // μ̄ = 0.7: the hybrid stays periodic with PI (Kd = 0) and with PID.
/// for point in &sweep.points {
///     assert_eq!(point.hybrid.as_ref().unwrap().classification, RegimeKind::Periodic);
/// }
/// ```
pub fn design_sweep<M: SplitSystem>(
    base: &M,
    parameter: &str,
    values: &[f64],
    settings: &PointSettings,
    initial: &InitialState,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<DesignSweep<M>> {
    let points = design_points(base, parameter, values)?;
    let shared_reference = !M::affects_reference(parameter);
    let analyse_reference = |p: &M| -> PointOutcome<PointResult> {
        let system = p.reference()?;
        Ok(analyse_point(&system, &initial.reference(), settings)?)
    };
    let reference_once = shared_reference.then(|| analyse_reference(&points[0]));
    let results = par_map(
        &points,
        |p| {
            let reference = match &reference_once {
                Some(r) => r.clone(),
                None => analyse_reference(p),
            };
            let hybrid = p
                .hybrid()
                .and_then(|h| {
                    let y0 = initial.hybrid(&h)?;
                    analyse_point(&h, &y0, settings)
                })
                .map_err(PointFailure::from);
            let err_lambda1 = super::sweep::err_lambda1(&reference, &hybrid);
            let interface = p
                .interface()
                .ok()
                .map(|i| i.error_at(p.forcing_frequency()));
            (reference, hybrid, err_lambda1, interface)
        },
        progress,
    );
    Ok(DesignSweep {
        parameter: parameter.to_string(),
        base: *base,
        settings: settings.clone(),
        initial: initial.clone(),
        points: values
            .iter()
            .zip(results)
            .map(
                |(&value, (reference, hybrid, err_lambda1, interface))| DesignPoint {
                    value,
                    reference,
                    hybrid,
                    err_lambda1,
                    interface,
                },
            )
            .collect(),
    })
}

/// The parameter sets of a design sweep: `base` with `parameter` at each value.
///
/// # Errors
/// [`Error::InvalidParameter`] for an unknown parameter, an empty or oversized
/// grid, or a value out of its range.
pub fn design_points<M: SplitSystem>(base: &M, parameter: &str, values: &[f64]) -> Result<Vec<M>> {
    if M::spec(parameter).is_none() {
        return Err(unknown_parameter::<M>(parameter));
    }
    if values.is_empty() || values.len() > MAX_POINTS {
        return Err(Error::invalid(
            "values",
            format!("{} values", values.len()),
            format!("1 to {MAX_POINTS} values"),
        ));
    }
    values
        .iter()
        .map(|&v| {
            let mut p = *base;
            p.set(parameter, v)?;
            p.validate_ranges().map(|()| p)
        })
        .collect()
}

/// The grid `start, start + step, …` of `count` values from `start` to `end`
/// inclusive (`count = 1`: `start` alone). Each value is `start + i (end − start)/(count − 1)`,
/// not accumulated, and the last is `end` exactly.
///
/// # Errors
/// [`Error::InvalidParameter`] for non-finite ends or a count of 0 or above [`MAX_POINTS`].
pub fn linear_grid(start: f64, end: f64, count: usize) -> Result<Vec<f64>> {
    if !(start.is_finite() && end.is_finite()) {
        return Err(Error::invalid(
            "values",
            grid_text(start, end, count),
            "finite ends",
        ));
    }
    if count == 0 || count > MAX_POINTS {
        return Err(Error::invalid(
            "values",
            grid_text(start, end, count),
            format!("a count from 1 to {MAX_POINTS}"),
        ));
    }
    if count == 1 {
        return Ok(vec![start]);
    }
    let n = (count - 1) as f64;
    let step = (end - start) / n;
    Ok((0..count)
        .map(|i| {
            if i == count - 1 {
                end
            } else if step.is_finite() {
                start + i as f64 * step
            } else {
                // `end − start` overflowed (ends of opposite signs near
                // `f64::MAX`): the weighted mean of the ends, whose terms
                // have opposite signs and so cannot overflow.
                let t = i as f64 / n;
                start * (1.0 - t) + end * t
            }
        })
        .collect())
}

/// The geometric grid of `count` values from `start` to `end` inclusive, both
/// positive: `start (end/start)^{i/(count−1)}`, the first `start` and the
/// last `end` exactly. For gains swept over decades.
///
/// Computed in log space, as `10^x` for `x` on the [`linear_grid`] from
/// `log10 start` to `log10 end`: the ratio `end/start` itself overflows for
/// ends far apart (`1e-320` to `1`: `1e320` is beyond `f64`), while the
/// exponents stay between those of the ends. Base 10 makes a grid of whole decades exact
/// (`1:1000:4` is 1, 10, 100, 1000). Each value is clamped into the ends'
/// interval, against rounding past an end that is near `f64::MAX`.
///
/// # Errors
/// As [`linear_grid`], and [`Error::InvalidParameter`] unless both ends are
/// positive and finite.
pub fn geometric_grid(start: f64, end: f64, count: usize) -> Result<Vec<f64>> {
    if !(start > 0.0 && end > 0.0 && start.is_finite() && end.is_finite()) {
        return Err(Error::invalid(
            "values",
            grid_text(start, end, count),
            "positive finite ends for a logarithmic grid",
        ));
    }
    let exponents = linear_grid(start.log10(), end.log10(), count).map_err(|_| {
        Error::invalid(
            "values",
            grid_text(start, end, count),
            format!("a count from 1 to {MAX_POINTS}"),
        )
    })?;
    let last = exponents.len() - 1;
    let (lo, hi) = (start.min(end), start.max(end));
    Ok(exponents
        .iter()
        .enumerate()
        .map(|(i, &x)| match i {
            0 => start,
            i if i == last => end,
            _ => 10f64.powf(x).clamp(lo, hi),
        })
        .collect())
}

/// A grid as the user writes it, numbers short: `1e-320:1:3`.
fn grid_text(start: f64, end: f64, count: usize) -> String {
    format!("{}:{}:{count}", short(start), short(end))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::RegimeKind;
    use crate::models::Parameters;

    fn quick() -> PointSettings {
        PointSettings {
            transient: 100.0,
            t_end: 600.0,
            ..PointSettings::default()
        }
    }

    #[test]
    fn linear_grid_hits_both_ends_and_rejects_bad_counts() {
        assert_eq!(
            linear_grid(0.0, 1.0, 5).unwrap(),
            [0.0, 0.25, 0.5, 0.75, 1.0]
        );
        assert_eq!(linear_grid(2.0, 7.0, 1).unwrap(), [2.0]);
        assert_eq!(*linear_grid(0.0, 0.3, 7).unwrap().last().unwrap(), 0.3);
        assert!(linear_grid(0.0, 1.0, 0).is_err());
        assert!(linear_grid(0.0, f64::NAN, 3).is_err());
        let g = geometric_grid(1.0, 1000.0, 4).unwrap();
        assert_eq!((g[0], g[3]), (1.0, 1000.0));
        assert!(
            (g[1] - 10.0).abs() < 1e-12 && (g[2] - 100.0).abs() < 1e-12,
            "{g:?}"
        );
        assert_eq!(geometric_grid(5.0, 7.0, 1).unwrap(), [5.0]);
        assert!(geometric_grid(0.0, 1.0, 3).is_err());
    }

    #[test]
    fn geometric_grid_spans_ends_whose_ratio_overflows() {
        // 1e-320 / 1 is 1e320, beyond f64; the midpoint is the geometric
        // mean sqrt(start · 1) of the ends as stored (1e-320 is subnormal,
        // 9.99989e-321, so the mean is 9.99994e-161, not 1e-160).
        let start = 1e-320;
        let g = geometric_grid(start, 1.0, 3).unwrap();
        assert_eq!((g[0], g[2]), (start, 1.0));
        let mean = f64::sqrt(start);
        assert!(((g[1] - mean) / mean).abs() < 1e-12, "{g:?} {mean:e}");
        // Whole decades are exact, ascending and descending.
        assert_eq!(
            geometric_grid(1.0, 1000.0, 4).unwrap(),
            [1.0, 10.0, 100.0, 1000.0]
        );
        assert_eq!(
            geometric_grid(1e3, 1e-3, 7).unwrap(),
            [1e3, 1e2, 1e1, 1.0, 1e-1, 1e-2, 1e-3]
        );
        // Every value stays within the ends, even next to f64::MAX.
        let g = geometric_grid(f64::MAX / 2.0, f64::MAX, MAX_POINTS).unwrap();
        assert!(g.iter().all(|v| v.is_finite() && *v >= f64::MAX / 2.0));
        assert!(g.windows(2).all(|w| w[0] <= w[1]));
        for (start, end) in [(f64::INFINITY, 1.0), (1.0, f64::NAN), (-1.0, 1.0)] {
            assert!(geometric_grid(start, end, 3).is_err(), "{start}:{end}");
        }
        let err = geometric_grid(1e-320, 1.0, 0).unwrap_err().to_string();
        assert_eq!(
            err,
            "invalid values = 1e-320:1:0: expected a count from 1 to 10000"
        );
    }

    #[test]
    fn linear_grid_spans_ends_whose_difference_overflows() {
        // MAX − (−MAX) overflows; the grid is still symmetric about 0.
        let g = linear_grid(-f64::MAX, f64::MAX, 5).unwrap();
        for (i, v) in g.iter().enumerate() {
            // (i − 2) · MAX/2 is exact in f64.
            let expected = (i as f64 - 2.0) * (f64::MAX / 2.0);
            assert!(
                (v - expected).abs() <= 4.0 * f64::EPSILON * f64::MAX / 2.0,
                "{g:?}"
            );
        }
        assert_eq!(g[2], 0.0);
        let err = linear_grid(1e308, f64::INFINITY, 2)
            .unwrap_err()
            .to_string();
        assert_eq!(err, "invalid values = 1e308:inf:2: expected finite ends");
    }

    #[test]
    fn derivative_gain_sweep_shares_the_reference_and_keeps_the_order() {
        // μ̄ = 0.7 (periodic): Kd = 0 is the paper's PI, whose hybrid is
        // periodic too; every point must match a direct analysis of itself.
        let base = Parameters {
            mu_bar: 0.7,
            ..Parameters::default()
        };
        let initial = InitialState::default();
        let values = [0.2, 0.0];
        let s = design_sweep(&base, "k_d", &values, &quick(), &initial, &|_, _| {}).unwrap();
        assert_eq!(s.points.len(), 2);
        assert_eq!(s.points[0].reference, s.points[1].reference);
        for (point, &k_d) in s.points.iter().zip(&values) {
            assert_eq!(point.value, k_d);
            let p = Parameters { k_d, ..base };
            let h = p.hybrid().unwrap();
            let direct = analyse_point(&h, &initial.hybrid(&h).unwrap(), &quick()).unwrap();
            assert_eq!(point.hybrid.as_ref().unwrap(), &direct);
            assert_eq!(
                point.hybrid.as_ref().unwrap().classification,
                RegimeKind::Periodic
            );
            // Both periodic: Eq. 31's premise (both chaotic) does not hold.
            assert_eq!(point.err_lambda1, None);
            assert_eq!(
                point.interface,
                Some(p.interface().unwrap().error_at(p.omega))
            );
        }
        // Same numbers on one thread as on the default pool.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let one = pool
            .install(|| design_sweep(&base, "k_d", &values, &quick(), &initial, &|_, _| {}))
            .unwrap();
        assert_eq!(one, s);
    }

    #[test]
    fn unstable_points_are_recorded_and_bad_grids_rejected() {
        // Ma = 100 with Kp = 0 makes Dp non-Hurwitz at Ki = 100 (README table).
        let base = Parameters {
            m_a: 100.0,
            k_p: 0.0,
            ..Parameters::default()
        };
        let s = design_sweep(
            &base,
            "k_i",
            &[100.0],
            &quick(),
            &InitialState::default(),
            &|_, _| {},
        )
        .unwrap();
        let e = s.points[0].hybrid.as_ref().unwrap_err();
        assert!(e.message.contains("unstable interface"), "{e}");
        assert_eq!(e.kind, crate::study::sweep::FailureKind::UnstableInterface);
        assert!(s.points[0].reference.is_ok() && s.points[0].err_lambda1.is_none());
        let none = |name: &str, values: &[f64]| {
            design_sweep(
                &base,
                name,
                values,
                &quick(),
                &InitialState::default(),
                &|_, _| {},
            )
            .unwrap_err()
            .to_string()
        };
        assert!(none("kd", &[0.1]).contains("did you mean `k_d`"));
        assert!(none("k_d", &[]).contains("values"));
        assert!(none("k_d", &[-1.0]).contains("k_d"));
    }
}
