//! The correlation sum `C(r)` of paper Eq. (29) on a log-spaced grid of radii.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::grid::{budget_radius, distance_key, Grid, Prepared};
use super::{fail, prepare, CorrelationSettings, Metric, PeriodicComponent};
use crate::error::{Error, Result};

/// The log-spaced radii `r_k = r_max · 10^{−(n−1−k)/per_decade}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RadiusGrid {
    /// Largest radius. Default `None`: the diameter of the set's bounding box
    /// in the metric (so `C` saturates) when all `N(N−1)/2` pairs fit in
    /// `max_pairs`; otherwise the radius below which about `max_pairs` pairs
    /// lie, estimated from the pair distances of an evenly strided subsample
    /// of 2000 points.
    pub r_max: Option<f64>,
    /// Smallest radius. Default `None`: `r_max · 10^{−decades}`.
    pub r_min: Option<f64>,
    /// Decades below `r_max` when `r_min` is not given. Default 4.
    pub decades: f64,
    /// Radii per decade. Default 12.
    pub per_decade: usize,
    /// Pair budget for the automatic `r_max`. Default 3·10⁷ (about a
    /// second on one core).
    pub max_pairs: u64,
}

impl Default for RadiusGrid {
    fn default() -> Self {
        Self {
            r_max: None,
            r_min: None,
            decades: 4.0,
            per_decade: 12,
            max_pairs: 30_000_000,
        }
    }
}

/// `C(r)` on a grid of radii, with how it was obtained.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrelationSum {
    /// `N`.
    pub n_points: usize,
    /// Coordinates per point.
    pub dim: usize,
    /// Distance used.
    pub metric: Metric,
    /// Periodic coordinates.
    pub periodic: Vec<PeriodicComponent>,
    /// Bounding-box diameter in the metric (periodic coordinates count `P/2`).
    pub diameter: f64,
    /// Whether `r_max` was lowered below the diameter to keep within the pair budget.
    pub r_max_from_pair_budget: bool,
    /// Radii, increasing.
    pub radii: Vec<f64>,
    /// Unordered pairs `i < j` with distance `≤ r_k`.
    pub pair_counts: Vec<u64>,
    /// `C(r_k) = 2 · pair_counts[k] / N²` (Eq. 29).
    pub correlation: Vec<f64>,
    /// Candidate pairs whose distance was computed (cost indicator).
    pub distance_evaluations: u64,
}

/// Correlation integral `C(r)` of paper Eq. (29) on the log-spaced radii of
/// `settings.radii`, for points of any dimension (each `AsRef<[f64]>`).
///
/// # Errors
/// [`Error::Analysis`] for fewer than 3 points, ragged or non-finite points,
/// or a set whose points all coincide (no radius scale);
/// [`Error::InvalidParameter`] for bad periodic components or radii.
pub fn correlation_sum<P: AsRef<[f64]>>(
    points: &[P],
    settings: &CorrelationSettings,
) -> Result<CorrelationSum> {
    let p = prepare(points, settings)?;
    sum_prepared(&p, settings)
}

pub(super) fn sum_prepared(p: &Prepared, settings: &CorrelationSettings) -> Result<CorrelationSum> {
    let metric = settings.metric;
    let grid_cfg = &settings.radii;
    let diameter = p.diameter(metric);
    if diameter == 0.0 {
        return Err(fail("all points coincide".into()));
    }
    if grid_cfg.per_decade == 0 {
        return Err(Error::invalid("per_decade", 0, "at least 1"));
    }
    let total_pairs = p.n as u64 * (p.n as u64 - 1) / 2;
    let (r_max, from_budget) = match grid_cfg.r_max {
        Some(r) if r.is_finite() && r > 0.0 => (r, false),
        Some(r) => return Err(Error::invalid("r_max", r, "finite and > 0")),
        None if total_pairs <= grid_cfg.max_pairs => (diameter, false),
        None => {
            let r = budget_radius(p, metric, grid_cfg.max_pairs.max(1));
            if r > 0.0 {
                (r.min(diameter), r < diameter)
            } else {
                (diameter, false)
            }
        }
    };
    let r_min = match grid_cfg.r_min {
        Some(r) if r.is_finite() && r > 0.0 && r < r_max => r,
        Some(r) => {
            return Err(Error::invalid(
                "r_min",
                r,
                format!("finite, > 0 and below r_max = {r_max}"),
            ))
        }
        None if grid_cfg.decades.is_finite() && grid_cfg.decades > 0.0 => {
            r_max * 10f64.powf(-grid_cfg.decades)
        }
        None => {
            return Err(Error::invalid(
                "decades",
                grid_cfg.decades,
                "finite and > 0",
            ))
        }
    };
    let steps = ((r_max / r_min).log10() * grid_cfg.per_decade as f64).ceil() as usize;
    let steps = steps.max(1);
    let (l0, l1) = (r_min.ln(), r_max.ln());
    let mut radii: Vec<f64> = (0..=steps)
        .map(|k| (l0 + (l1 - l0) * k as f64 / steps as f64).exp())
        .collect();
    // Exact ends despite exp/ln round-off.
    radii[0] = r_min;
    radii[steps] = r_max;
    let thresholds: Vec<f64> = radii
        .iter()
        .map(|&r| match metric {
            Metric::Euclidean => r * r,
            Metric::Max => r,
        })
        .collect();
    let top = thresholds[steps];

    let grid = Grid::new(p, r_max);
    let nb = thresholds.len();
    let dim = p.dim;
    // Bin of a distance key: a guess from the log spacing, corrected against
    // the exact thresholds (no branchy binary search in the hot loop). The
    // guess needs only a cheap logarithm: the correction makes the bin exact.
    let key_power = match metric {
        Metric::Euclidean => 2.0,
        Metric::Max => 1.0,
    };
    let dl = (l1 - l0) / steps as f64;
    let bin = |d: f64| -> usize {
        if d <= thresholds[0] {
            return 0;
        }
        let guess = ((approximate_ln(d) / key_power - l0) / dl).ceil();
        let mut k = (guess.max(0.0) as usize).min(steps);
        while k > 0 && thresholds[k - 1] >= d {
            k -= 1;
        }
        while thresholds[k] < d {
            k += 1;
        }
        k
    };
    let (hist, evals) = (0..grid.keys.len())
        .into_par_iter()
        .fold(
            || (vec![0u64; nb], 0u64, Vec::new()),
            |(mut hist, mut evals, mut neigh), c| {
                grid.neighbours(c, &mut neigh);
                let cell = |c: usize| &grid.coords[grid.starts[c] * dim..grid.starts[c + 1] * dim];
                let own = cell(c);
                for (a, xi) in own.chunks_exact(dim).enumerate() {
                    let mut visit = |block: &[f64]| {
                        for xj in block.chunks_exact(dim) {
                            let d = distance_key(xi, xj, &p.periods, metric);
                            if d <= top {
                                hist[bin(d)] += 1;
                            }
                        }
                        evals += (block.len() / dim) as u64;
                    };
                    // Own cell: the points after this one; other cells: those
                    // with a larger key, so each unordered pair is seen once.
                    visit(&own[(a + 1) * dim..]);
                    for &nc in neigh.iter().filter(|&&nc| nc > c) {
                        visit(cell(nc));
                    }
                }
                (hist, evals, neigh)
            },
        )
        .map(|(h, e, _)| (h, e))
        .reduce(
            || (vec![0u64; nb], 0u64),
            |(mut a, ea), (b, eb)| {
                a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                (a, ea + eb)
            },
        );
    let mut pair_counts = hist;
    for k in 1..nb {
        pair_counts[k] += pair_counts[k - 1];
    }
    let n2 = (p.n as f64).powi(2);
    let correlation = pair_counts.iter().map(|&c| 2.0 * c as f64 / n2).collect();
    Ok(CorrelationSum {
        n_points: p.n,
        dim: p.dim,
        metric,
        periodic: settings.periodic.clone(),
        diameter,
        r_max_from_pair_budget: from_budget,
        radii,
        pair_counts,
        correlation,
        distance_evaluations: evals,
    })
}

/// `ln x` to within 0.01 for a positive `x`, from its binary exponent and a
/// quadratic in the mantissa `m ∈ [1, 2)`: `log₂ m ≈ (m − 1)(4 − m)/3`
/// exact at both ends (`log₂ 1 = 0`, `log₂ 2 = 1`), maximum error 0.00971 in
/// `log₂`; subnormal and non-finite `x` take the exact `ln`. Only used for the
/// first guess of a bin that is then corrected against the exact thresholds.
fn approximate_ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let biased = (bits >> 52) & 0x7ff;
    if biased == 0 || biased == 0x7ff {
        return x.ln();
    }
    let m = f64::from_bits((bits & ((1_u64 << 52) - 1)) | (1023_u64 << 52));
    let u = m - 1.0;
    let log2 = (biased as f64 - 1023.0) + u * (4.0 - u) / 3.0;
    log2 * std::f64::consts::LN_2
}

#[cfg(test)]
mod approximate_ln_tests {
    use super::approximate_ln;

    #[test]
    fn the_cheap_logarithm_is_within_its_bound_of_ln() {
        let bound = 0.0098 * std::f64::consts::LN_2;
        for k in -3000..3000 {
            let x = 10f64.powf(k as f64 / 10.0) * 1.37;
            if x.is_finite() && x > 0.0 {
                assert!((approximate_ln(x) - x.ln()).abs() <= bound, "x = {x}");
            }
        }
        assert_eq!(approximate_ln(1.0), 0.0);
        assert_eq!(approximate_ln(4.0), 2.0 * std::f64::consts::LN_2);
        assert_eq!(approximate_ln(5e-320), 5e-320_f64.ln());
    }
}
