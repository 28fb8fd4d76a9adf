//! Correlation integral and correlation exponent of a point set (Grassberger &
//! Procaccia 1983, *Characterization of strange attractors*, PRL 50, 346;
//! paper Eqs. 29–30).
//!
//! `C(r) = (1/N²) Σ_{i≠j} H(r − |X_i − X_j|)` with the paper's `1/N²`
//! normalisation (Eq. 29): the sum runs over ordered pairs, so `C` rises to
//! `(N − 1)/N`, not 1, once `r` exceeds the diameter; `H(0) = 1` (a pair at
//! distance exactly `r` counts). The exponent `ν` is the slope of `ln C`
//! against `ln r` over a scaling region (Eq. 30).
//!
//! Cost: pairs closer than `r_max` are found with a box grid of cell side
//! `≥ r_max` over (at most) three coordinates, counted once and binned into
//! the radius grid, so the work is `O(N · neighbours within r_max)` instead of
//! `O(N²)`. A hand-written grid rather than a k-d tree crate: all radii share
//! one search radius, the sets are 2–5 dimensional, and a sorted grid visits
//! each candidate pair once with no per-query tree walk; it also handles
//! periodic (angle) coordinates by wrapping cell indices, which general k-d
//! tree crates do not. For large `N` the default `r_max` is lowered so that
//! about [`RadiusGrid::max_pairs`] pairs are counted (see [`RadiusGrid`]).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::angle::periodic_distance;
use crate::error::{Error, Result};

/// Distance between points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    /// `sqrt(Σ Δ_i²)`.
    #[default]
    Euclidean,
    /// `max_i |Δ_i|`.
    Max,
}

/// A coordinate measured on a circle (e.g. a wrapped angle, period 2π): its
/// difference is the smallest one, `min(|Δ| mod P, P − |Δ| mod P)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeriodicComponent {
    /// Index of the coordinate.
    pub index: usize,
    /// Its period `P`.
    pub period: f64,
}

impl PeriodicComponent {
    /// An angle coordinate (period 2π).
    pub fn angle(index: usize) -> Self {
        Self {
            index,
            period: std::f64::consts::TAU,
        }
    }
}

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

/// Automatic choice of the scaling region.
///
/// Rule: keep the radii above the noise floor (at least `min_pairs` pairs)
/// and below saturation (`C ≤ max_correlation`). At each kept radius take
/// the local slope `s_k = Δ ln C / Δ ln r` by a central difference over a
/// factor `slope_baseline` in `r`. The scaling region is the widest run of
/// consecutive radii whose local slopes all stay within `slope_tolerance` of
/// the run's mean slope (ties: the smaller largest deviation), and it must
/// span at least a factor `min_span` in `r`. `ν` is the least-squares slope
/// of `ln C` on `ln r` over that run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AutoScaling {
    /// Noise floor: fewest pairs at a radius. Default 50 (a 14 % Poisson error).
    pub min_pairs: u64,
    /// Saturation guard: largest `C` used. Default 0.1.
    pub max_correlation: f64,
    /// Largest deviation of a local slope from the window's mean. Default 0.1.
    pub slope_tolerance: f64,
    /// Smallest `r_max/r_min` of the region. Default 10 (one decade).
    pub min_span: f64,
    /// Ratio of radii across which a local slope is taken. Default 2.
    pub slope_baseline: f64,
}

impl Default for AutoScaling {
    fn default() -> Self {
        Self {
            min_pairs: 50,
            max_correlation: 0.1,
            slope_tolerance: 0.1,
            min_span: 10.0,
            slope_baseline: 2.0,
        }
    }
}

/// How the fit region is chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ScalingRegion {
    /// By the rule of [`AutoScaling`].
    Auto(AutoScaling),
    /// All grid radii in `[r_min, r_max]` with at least one pair.
    Fixed {
        /// Lower end.
        r_min: f64,
        /// Upper end.
        r_max: f64,
    },
}

impl Default for ScalingRegion {
    fn default() -> Self {
        Self::Auto(AutoScaling::default())
    }
}

/// Settings of [`correlation_sum`] and [`correlation_exponent`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CorrelationSettings {
    /// Distance. Default Euclidean.
    pub metric: Metric,
    /// Coordinates measured on a circle. Default none.
    pub periodic: Vec<PeriodicComponent>,
    /// The radii.
    pub radii: RadiusGrid,
    /// The fit region.
    pub scaling: ScalingRegion,
    /// A fitted `ν` below this marks the set as degenerate (finitely many
    /// points at this resolution). Default 0.05; 0 disables the check.
    pub degenerate_below: f64,
}

impl Default for CorrelationSettings {
    fn default() -> Self {
        Self {
            metric: Metric::default(),
            periodic: Vec::new(),
            radii: RadiusGrid::default(),
            scaling: ScalingRegion::default(),
            degenerate_below: 0.05,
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

/// A least-squares fit of `ln C = ν ln r + c` over a region of radii.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScalingFit {
    /// `ν`.
    pub exponent: f64,
    /// Standard error of the least-squares slope. Residuals of a cumulative
    /// count are correlated, so this understates the uncertainty; see
    /// `uncertainty`.
    pub stderr: f64,
    /// `max(stderr, local_slope_std)`: the half-width to quote.
    pub uncertainty: f64,
    /// Intercept `c`.
    pub intercept: f64,
    /// Mean of the local slopes in the region.
    pub local_slope_mean: f64,
    /// Their sample standard deviation (0 if fewer than 2).
    pub local_slope_std: f64,
    /// Their smallest value.
    pub local_slope_min: f64,
    /// Their largest value.
    pub local_slope_max: f64,
    /// Smallest radius of the region.
    pub r_min: f64,
    /// Largest radius of the region.
    pub r_max: f64,
    /// Radii in the region.
    pub n_points: usize,
    /// Fewest pairs at a radius in the region.
    pub min_pair_count: u64,
    /// `"auto"` or `"fixed"`.
    pub region: &'static str,
}

/// The correlation exponent, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum ExponentEstimate {
    /// A scaling region was found and fitted.
    Fitted(ScalingFit),
    /// The set is (at this resolution) a finite set of points, e.g. the
    /// section of a periodic orbit: `C` is flat, `ν ≈ 0` carries no information.
    Degenerate {
        /// Why.
        reason: String,
    },
    /// No region satisfies the rule (too few points, too short a range).
    NoScalingRegion {
        /// Why, with the best candidate found.
        reason: String,
    },
}

/// The result of [`correlation_exponent`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrelationExponent {
    /// The estimate.
    pub estimate: ExponentEstimate,
    /// The correlation sum it was fitted to (`None` if all points coincide).
    pub sum: Option<CorrelationSum>,
    /// The settings used.
    pub settings: CorrelationSettings,
}

impl CorrelationExponent {
    /// `ν` if fitted.
    pub fn value(&self) -> Option<f64> {
        match &self.estimate {
            ExponentEstimate::Fitted(f) => Some(f.exponent),
            _ => None,
        }
    }

    /// The fit, if any.
    pub fn fit(&self) -> Option<&ScalingFit> {
        match &self.estimate {
            ExponentEstimate::Fitted(f) => Some(f),
            _ => None,
        }
    }
}

fn fail(reason: String) -> Error {
    Error::Analysis {
        analysis: "correlation sum",
        reason,
    }
}

/// Points copied into one flat buffer, periodic coordinates reduced to `[0, P)`.
struct Prepared {
    n: usize,
    dim: usize,
    coords: Vec<f64>,
    /// Period of each coordinate, 0 for an ordinary one.
    periods: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

fn prepare<P: AsRef<[f64]>>(points: &[P], settings: &CorrelationSettings) -> Result<Prepared> {
    let n = points.len();
    if n < 3 {
        return Err(fail(format!("need at least 3 points, got {n}")));
    }
    let dim = points[0].as_ref().len();
    if dim == 0 {
        return Err(fail("points have no coordinates".into()));
    }
    let mut periods = vec![0.0; dim];
    for pc in &settings.periodic {
        if pc.index >= dim {
            return Err(Error::invalid(
                "periodic index",
                pc.index,
                format!("an index below the dimension {dim}"),
            ));
        }
        if !(pc.period.is_finite() && pc.period > 0.0) {
            return Err(Error::invalid("period", pc.period, "finite and > 0"));
        }
        periods[pc.index] = pc.period;
    }
    let mut coords = Vec::with_capacity(n * dim);
    for (k, p) in points.iter().enumerate() {
        let p = p.as_ref();
        if p.len() != dim {
            return Err(fail(format!(
                "point {k} has {} coordinates, expected {dim}",
                p.len()
            )));
        }
        for (i, &x) in p.iter().enumerate() {
            if !x.is_finite() {
                return Err(fail(format!("point {k} is not finite: {p:?}")));
            }
            coords.push(if periods[i] > 0.0 {
                x.rem_euclid(periods[i])
            } else {
                x
            });
        }
    }
    let mut lo = vec![f64::INFINITY; dim];
    let mut hi = vec![f64::NEG_INFINITY; dim];
    for p in coords.chunks_exact(dim) {
        for i in 0..dim {
            lo[i] = lo[i].min(p[i]);
            hi[i] = hi[i].max(p[i]);
        }
    }
    Ok(Prepared {
        n,
        dim,
        coords,
        periods,
        lo,
        hi,
    })
}

impl Prepared {
    fn point(&self, k: usize) -> &[f64] {
        &self.coords[k * self.dim..(k + 1) * self.dim]
    }

    /// Largest possible difference along each coordinate.
    fn extents(&self) -> Vec<f64> {
        (0..self.dim)
            .map(|i| {
                let e = self.hi[i] - self.lo[i];
                if self.periods[i] > 0.0 {
                    e.min(0.5 * self.periods[i])
                } else {
                    e
                }
            })
            .collect()
    }

    fn diameter(&self, metric: Metric) -> f64 {
        let e = self.extents();
        match metric {
            Metric::Euclidean => e.iter().map(|x| x * x).sum::<f64>().sqrt(),
            Metric::Max => e.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// Distance, squared for the Euclidean metric (so thresholds are squared too).
#[inline]
fn distance_key(a: &[f64], b: &[f64], periods: &[f64], metric: Metric) -> f64 {
    let mut acc = 0.0f64;
    for i in 0..a.len() {
        let d = if periods[i] > 0.0 {
            periodic_distance(a[i], b[i], periods[i])
        } else {
            (a[i] - b[i]).abs()
        };
        match metric {
            Metric::Euclidean => acc += d * d,
            Metric::Max => acc = acc.max(d),
        }
    }
    acc
}

/// `r_max` for which about `budget` of the `N(N−1)/2` pairs are closer, from
/// the pair distances of an evenly strided subsample.
fn budget_radius(p: &Prepared, metric: Metric, budget: u64) -> f64 {
    const SUBSAMPLE: usize = 2000;
    let m = p.n.min(SUBSAMPLE);
    let idx: Vec<usize> = (0..m).map(|k| k * p.n / m).collect();
    let mut d = Vec::with_capacity(m * (m - 1) / 2);
    for (a, &i) in idx.iter().enumerate() {
        for &j in &idx[a + 1..] {
            d.push(distance_key(p.point(i), p.point(j), &p.periods, metric));
        }
    }
    let total = p.n as f64 * (p.n as f64 - 1.0) / 2.0;
    let q = (budget as f64 / total).min(1.0);
    let k = ((q * d.len() as f64) as usize).clamp(1, d.len()) - 1;
    let (_, r, _) = d.select_nth_unstable_by(k, f64::total_cmp);
    match metric {
        Metric::Euclidean => r.sqrt(),
        Metric::Max => *r,
    }
}

/// The box grid: points sorted by cell, one entry per occupied cell.
struct Grid {
    /// Coordinates in cell order (a contiguous copy, for cache locality).
    coords: Vec<f64>,
    /// Occupied cells: key and first point in cell order (plus a sentinel end).
    keys: Vec<u64>,
    starts: Vec<usize>,
    /// Per grid axis: coordinate, cell width, cell count, periodic?
    axes: Vec<(usize, f64, u64, bool)>,
    strides: Vec<u64>,
}

impl Grid {
    fn new(p: &Prepared, r_max: f64) -> Grid {
        // Cells per axis are capped so the linear key fits in 63 bits.
        const MAX_CELLS: u64 = 1 << 20;
        let mut candidates: Vec<(usize, f64)> = (0..p.dim)
            .map(|i| {
                let len = if p.periods[i] > 0.0 {
                    p.periods[i]
                } else {
                    p.hi[i] - p.lo[i]
                };
                (i, len / r_max)
            })
            .filter(|&(_, cells)| cells >= 3.0)
            .collect();
        // Grid the (up to) three coordinates that split the set finest.
        candidates.sort_by(|a, b| b.1.total_cmp(&a.1));
        candidates.truncate(3);
        let axes: Vec<(usize, f64, u64, bool)> = candidates
            .iter()
            .map(|&(i, _)| {
                if p.periods[i] > 0.0 {
                    let m = ((p.periods[i] / r_max).floor() as u64).clamp(1, MAX_CELLS);
                    (i, p.periods[i] / m as f64, m, true)
                } else {
                    let len = p.hi[i] - p.lo[i];
                    let w = r_max.max(len / (MAX_CELLS - 1) as f64);
                    (i, w, (len / w).floor() as u64 + 1, false)
                }
            })
            .collect();
        let mut strides = Vec::with_capacity(axes.len());
        let mut s = 1u64;
        for a in &axes {
            strides.push(s);
            s *= a.2;
        }
        let key_of = |k: usize| -> u64 {
            let x = p.point(k);
            axes.iter()
                .zip(&strides)
                .map(|(&(i, w, m, periodic), &st)| {
                    let origin = if periodic { 0.0 } else { p.lo[i] };
                    let c = (((x[i] - origin) / w).floor() as u64).min(m - 1);
                    c * st
                })
                .sum()
        };
        let mut keyed: Vec<(u64, usize)> = (0..p.n).map(|k| (key_of(k), k)).collect();
        keyed.sort_unstable();
        let mut keys = Vec::new();
        let mut starts = Vec::new();
        for (pos, &(key, _)) in keyed.iter().enumerate() {
            if keys.last() != Some(&key) {
                keys.push(key);
                starts.push(pos);
            }
        }
        starts.push(keyed.len());
        Grid {
            coords: keyed
                .iter()
                .flat_map(|&(_, k)| p.point(k).iter().copied())
                .collect(),
            keys,
            starts,
            axes,
            strides,
        }
    }

    /// Distinct occupied neighbour cells (including itself) of cell `c`, by index.
    fn neighbours(&self, c: usize, out: &mut Vec<usize>) {
        out.clear();
        let key = self.keys[c];
        let coords: Vec<u64> = self
            .axes
            .iter()
            .zip(&self.strides)
            .map(|(a, &st)| (key / st) % a.2)
            .collect();
        let mut cand: Vec<u64> = vec![0];
        for (a, (&(_, _, m, periodic), &st)) in self.axes.iter().zip(&self.strides).enumerate() {
            let mut next = Vec::with_capacity(cand.len() * 3);
            let mut offs: Vec<u64> = Vec::with_capacity(3);
            for delta in [-1i64, 0, 1] {
                let ci = coords[a] as i64 + delta;
                let ci = if periodic {
                    ci.rem_euclid(m as i64)
                } else if ci < 0 || ci >= m as i64 {
                    continue;
                } else {
                    ci
                };
                // Fewer than three cells on a periodic axis would repeat a cell.
                if !offs.contains(&(ci as u64)) {
                    offs.push(ci as u64);
                }
            }
            for &base in &cand {
                for &o in &offs {
                    next.push(base + o * st);
                }
            }
            cand = next;
        }
        for k in cand {
            if let Ok(idx) = self.keys.binary_search(&k) {
                out.push(idx);
            }
        }
    }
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

fn sum_prepared(p: &Prepared, settings: &CorrelationSettings) -> Result<CorrelationSum> {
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
    // the exact thresholds (no branchy binary search in the hot loop).
    let key_power = match metric {
        Metric::Euclidean => 2.0,
        Metric::Max => 1.0,
    };
    let dl = (l1 - l0) / steps as f64;
    let bin = |d: f64| -> usize {
        if d <= thresholds[0] {
            return 0;
        }
        let guess = ((d.ln() / key_power - l0) / dl).ceil();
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

/// Least squares `y = slope·x + c`: (slope, intercept, stderr of the slope).
fn least_squares(x: &[f64], y: &[f64]) -> (f64, f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let slope = sxy / sxx;
    let c = my - slope * mx;
    let ssr: f64 = x
        .iter()
        .zip(y)
        .map(|(a, b)| (b - c - slope * a).powi(2))
        .sum();
    let stderr = if x.len() > 2 {
        (ssr / (n - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    (slope, c, stderr)
}

fn stats(s: &[f64]) -> (f64, f64, f64, f64) {
    if s.is_empty() {
        return (f64::NAN, 0.0, f64::NAN, f64::NAN);
    }
    let n = s.len() as f64;
    let mean = s.iter().sum::<f64>() / n;
    let std = if s.len() > 1 {
        (s.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    let min = s.iter().copied().fold(f64::INFINITY, f64::min);
    let max = s.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (mean, std, min, max)
}

/// Half-width `h` (in grid steps) of the central difference for local slopes.
fn slope_half_width(sum: &CorrelationSum, baseline: f64) -> usize {
    let steps = sum.radii.len() - 1;
    let dlog = (sum.radii[steps] / sum.radii[0]).ln() / steps as f64;
    ((baseline.max(1.0 + 1e-9).ln() / dlog / 2.0).round() as usize).max(1)
}

/// Fits `ν` (paper Eq. 30) to a correlation sum over the region `region`;
/// `degenerate_below` as in [`CorrelationSettings`]. Never fails: a set with
/// no usable region comes back as [`ExponentEstimate::NoScalingRegion`] or
/// [`ExponentEstimate::Degenerate`] with the reason.
pub fn fit_scaling_region(
    sum: &CorrelationSum,
    region: &ScalingRegion,
    degenerate_below: f64,
) -> ExponentEstimate {
    let lr: Vec<f64> = sum.radii.iter().map(|r| r.ln()).collect();
    let lc: Vec<f64> = sum
        .correlation
        .iter()
        .map(|&c| if c > 0.0 { c.ln() } else { f64::NEG_INFINITY })
        .collect();
    let (a, b, local, name) = match region {
        ScalingRegion::Fixed { r_min, r_max } => {
            let ks: Vec<usize> = (0..sum.radii.len())
                .filter(|&k| {
                    sum.radii[k] >= *r_min && sum.radii[k] <= *r_max && sum.pair_counts[k] > 0
                })
                .collect();
            if ks.len() < 3 {
                return ExponentEstimate::NoScalingRegion {
                    reason: format!(
                        "fewer than 3 radii with pairs in the given region [{r_min}, {r_max}]"
                    ),
                };
            }
            let (a, b) = (ks[0], ks[ks.len() - 1]);
            let local: Vec<f64> = (a..b)
                .map(|k| (lc[k + 1] - lc[k]) / (lr[k + 1] - lr[k]))
                .collect();
            (a, b, local, "fixed")
        }
        ScalingRegion::Auto(cfg) => {
            let min_pairs = cfg.min_pairs.max(1);
            if sum.correlation[0] >= cfg.max_correlation {
                return ExponentEstimate::Degenerate {
                    reason: format!(
                        "C(r_min = {:e}) = {:.3} is already above the saturation guard {}: \
                         most pairs are closer than the smallest radius",
                        sum.radii[0], sum.correlation[0], cfg.max_correlation
                    ),
                };
            }
            let lo = sum.pair_counts.partition_point(|&c| c < min_pairs);
            let hi = sum
                .correlation
                .partition_point(|&c| c <= cfg.max_correlation);
            let h = slope_half_width(sum, cfg.slope_baseline);
            // Slopes exist at k in [lo + h, hi − 1 − h].
            if hi < lo + 2 * h + 3 {
                return ExponentEstimate::NoScalingRegion {
                    reason: format!(
                        "too few radii between the noise floor ({min_pairs} pairs) and \
                         saturation (C <= {}): {} usable",
                        cfg.max_correlation,
                        hi.saturating_sub(lo)
                    ),
                };
            }
            let first = lo + h;
            let slopes: Vec<f64> = (first..hi - h)
                .map(|k| (lc[k + h] - lc[k - h]) / (lr[k + h] - lr[k - h]))
                .collect();
            // Widest window of consistent local slopes; ties to the tighter one.
            let mut best: Option<(usize, usize, f64)> = None;
            for s0 in 0..slopes.len() {
                for s1 in s0 + 2..slopes.len() {
                    let w = &slopes[s0..=s1];
                    let mean = w.iter().sum::<f64>() / w.len() as f64;
                    let dev = w.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max);
                    if dev > cfg.slope_tolerance {
                        continue;
                    }
                    let better = match best {
                        None => true,
                        Some((b0, b1, bd)) => s1 - s0 > b1 - b0 || (s1 - s0 == b1 - b0 && dev < bd),
                    };
                    if better {
                        best = Some((s0, s1, dev));
                    }
                }
            }
            let Some((s0, s1, _)) = best else {
                return ExponentEstimate::NoScalingRegion {
                    reason: format!(
                        "no three consecutive local slopes agree within {}",
                        cfg.slope_tolerance
                    ),
                };
            };
            let (a, b) = (first + s0, first + s1);
            let span = sum.radii[b] / sum.radii[a];
            let mean = slopes[s0..=s1].iter().sum::<f64>() / (s1 - s0 + 1) as f64;
            if mean < degenerate_below {
                return ExponentEstimate::Degenerate {
                    reason: format!(
                        "C(r) is flat (slope {mean:.3}) over [{:e}, {:e}]: a finite set of points",
                        sum.radii[a], sum.radii[b]
                    ),
                };
            }
            if span < cfg.min_span {
                return ExponentEstimate::NoScalingRegion {
                    reason: format!(
                        "widest consistent window [{:e}, {:e}] (slope {mean:.3}) spans a factor \
                         {span:.2} < {}",
                        sum.radii[a], sum.radii[b], cfg.min_span
                    ),
                };
            }
            (a, b, slopes[s0..=s1].to_vec(), "auto")
        }
    };
    let (nu, intercept, stderr) = least_squares(&lr[a..=b], &lc[a..=b]);
    if nu < degenerate_below {
        return ExponentEstimate::Degenerate {
            reason: format!(
                "fitted slope {nu:.3} over [{:e}, {:e}]: a finite set of points",
                sum.radii[a], sum.radii[b]
            ),
        };
    }
    let (mean, std, min, max) = stats(&local);
    ExponentEstimate::Fitted(ScalingFit {
        exponent: nu,
        stderr,
        uncertainty: stderr.max(std),
        intercept,
        local_slope_mean: mean,
        local_slope_std: std,
        local_slope_min: min,
        local_slope_max: max,
        r_min: sum.radii[a],
        r_max: sum.radii[b],
        n_points: b - a + 1,
        min_pair_count: sum.pair_counts[a],
        region: name,
    })
}

/// Correlation exponent `ν` of a point set: [`correlation_sum`] (Eq. 29)
/// then [`fit_scaling_region`] (Eq. 30), Grassberger & Procaccia (1983).
/// In the paper the points are a Poincaré section.
///
/// # Errors
/// As [`correlation_sum`], except that a set whose points all coincide is
/// reported as [`ExponentEstimate::Degenerate`].
pub fn correlation_exponent<P: AsRef<[f64]>>(
    points: &[P],
    settings: &CorrelationSettings,
) -> Result<CorrelationExponent> {
    let p = prepare(points, settings)?;
    if p.diameter(settings.metric) == 0.0 {
        return Ok(CorrelationExponent {
            estimate: ExponentEstimate::Degenerate {
                reason: "all points coincide".into(),
            },
            sum: None,
            settings: settings.clone(),
        });
    }
    let sum = sum_prepared(&p, settings)?;
    let estimate = fit_scaling_region(&sum, &settings.scaling, settings.degenerate_below);
    Ok(CorrelationExponent {
        estimate,
        sum: Some(sum),
        settings: settings.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::TAU;

    /// xorshift64*: a fixed-seed generator so the tests need no RNG crate.
    struct XorShift(u64);
    impl XorShift {
        fn next_f64(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn henon(n: usize) -> Vec<[f64; 2]> {
        let (a, b) = (1.4, 0.3);
        let (mut x, mut y) = (0.1, 0.1);
        for _ in 0..1000 {
            (x, y) = (1.0 - a * x * x + y, b * x);
        }
        (0..n)
            .map(|_| {
                (x, y) = (1.0 - a * x * x + y, b * x);
                [x, y]
            })
            .collect()
    }

    fn brute_force(points: &[Vec<f64>], settings: &CorrelationSettings, radii: &[f64]) -> Vec<u64> {
        let p = prepare(points, settings).unwrap();
        let mut counts = vec![0u64; radii.len()];
        for i in 0..p.n {
            for j in i + 1..p.n {
                let d = distance_key(p.point(i), p.point(j), &p.periods, settings.metric);
                let d = match settings.metric {
                    Metric::Euclidean => d.sqrt(),
                    Metric::Max => d,
                };
                for (k, &r) in radii.iter().enumerate() {
                    if d <= r {
                        counts[k] += 1;
                    }
                }
            }
        }
        counts
    }

    /// The fit, echoed for `--nocapture` runs (the measured values in reviews).
    fn fitted<'a>(label: &str, e: &'a CorrelationExponent) -> &'a ScalingFit {
        let f = e
            .fit()
            .unwrap_or_else(|| panic!("{label}: no fit: {:?}", e.estimate));
        eprintln!(
            "{label}: nu = {:.4} ± {:.4} (OLS stderr {:.4}, local slopes {:.3}..{:.3}) \
             over [{:.2e}, {:.2e}] ({} radii, >= {} pairs)",
            f.exponent,
            f.uncertainty,
            f.stderr,
            f.local_slope_min,
            f.local_slope_max,
            f.r_min,
            f.r_max,
            f.n_points,
            f.min_pair_count
        );
        f
    }

    #[test]
    fn points_on_a_line() {
        let mut rng = XorShift(1);
        let pts: Vec<[f64; 2]> = (0..5000)
            .map(|_| {
                let t = rng.next_f64();
                [t, 0.5 * t]
            })
            .collect();
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        let f = fitted("line", &e);
        assert!((f.exponent - 1.0).abs() < 0.05, "{f:?}");
        assert!(f.r_max / f.r_min >= 10.0);
    }

    #[test]
    fn filled_square() {
        let mut rng = XorShift(2);
        let pts: Vec<[f64; 2]> = (0..20_000)
            .map(|_| [rng.next_f64(), rng.next_f64()])
            .collect();
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        let f = fitted("square", &e);
        assert!((f.exponent - 2.0).abs() < 0.1, "{f:?}");
        let s = CorrelationSettings {
            metric: Metric::Max,
            ..Default::default()
        };
        let f = correlation_exponent(&pts, &s).unwrap();
        assert!(
            (fitted("square max-norm", &f).exponent - 2.0).abs() < 0.1,
            "{:?}",
            f.estimate
        );
    }

    #[test]
    fn henon_attractor() {
        let pts = henon(50_000);
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        let f = fitted("henon 5e4", &e);
        assert!((f.exponent - 1.22).abs() < 0.05, "{f:?}");
        assert!(f.uncertainty < 0.1, "{f:?}");
    }

    #[test]
    fn henon_small_section_like_sample() {
        // About as many points as the paper's Poincaré sections (≈1591).
        let pts = henon(1600);
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        let f = fitted("henon 1600", &e);
        assert!((f.exponent - 1.22).abs() < 0.1, "{f:?}");
    }

    #[test]
    fn user_fixed_region() {
        let pts = henon(20_000);
        let s = CorrelationSettings {
            scaling: ScalingRegion::Fixed {
                r_min: 1e-3,
                r_max: 1e-1,
            },
            ..Default::default()
        };
        let e = correlation_exponent(&pts, &s).unwrap();
        let f = fitted("henon 2e4 fixed [1e-3, 1e-1]", &e);
        assert_eq!(f.region, "fixed");
        assert!(f.r_min >= 1e-3 && f.r_max <= 1e-1);
        assert!((f.exponent - 1.22).abs() < 0.06, "{f:?}");
    }

    #[test]
    fn repeated_points_are_degenerate() {
        let cycle = [[0.3, -1.2], [1.0, 0.4], [-2.0, 0.9]];
        let mut rng = XorShift(3);
        let pts: Vec<[f64; 2]> = (0..1591)
            .map(|k| {
                let p = cycle[k % 3];
                [p[0] + 1e-9 * rng.next_f64(), p[1] + 1e-9 * rng.next_f64()]
            })
            .collect();
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        assert!(
            matches!(e.estimate, ExponentEstimate::Degenerate { .. }),
            "{:?}",
            e.estimate
        );
        assert_eq!(
            serde_json::to_value(&e).unwrap()["estimate"]["status"],
            "degenerate"
        );
        let same = vec![[1.0, 2.0]; 10];
        let e = correlation_exponent(&same, &CorrelationSettings::default()).unwrap();
        assert!(matches!(e.estimate, ExponentEstimate::Degenerate { .. }));
        // Exactly repeated points with a saturation guard above 1/3.
        let exact: Vec<[f64; 2]> = (0..300).map(|k| cycle[k % 3]).collect();
        let s = CorrelationSettings {
            scaling: ScalingRegion::Auto(AutoScaling {
                max_correlation: 0.9,
                ..Default::default()
            }),
            ..Default::default()
        };
        let e = correlation_exponent(&exact, &s).unwrap();
        assert!(
            matches!(e.estimate, ExponentEstimate::Degenerate { .. }),
            "{:?}",
            e.estimate
        );
    }

    #[test]
    fn too_few_points_is_not_a_fit() {
        let mut rng = XorShift(4);
        let pts: Vec<[f64; 2]> = (0..20).map(|_| [rng.next_f64(), rng.next_f64()]).collect();
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        assert!(
            matches!(e.estimate, ExponentEstimate::NoScalingRegion { .. }),
            "{:?}",
            e.estimate
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let s = CorrelationSettings::default();
        assert!(correlation_exponent::<[f64; 2]>(&[], &s).is_err());
        assert!(correlation_exponent(&[[0.0, 1.0], [1.0, 0.0]], &s).is_err());
        assert!(correlation_exponent(&[[0.0, 1.0], [1.0, f64::NAN], [0.5, 0.5]], &s).is_err());
        let ragged = [vec![0.0, 1.0], vec![1.0], vec![0.5, 0.5]];
        assert!(correlation_exponent(&ragged, &s).is_err());
        let bad_periodic = CorrelationSettings {
            periodic: vec![PeriodicComponent::angle(5)],
            ..Default::default()
        };
        assert!(
            correlation_exponent(&[[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]], &bad_periodic).is_err()
        );
        assert!(correlation_sum(&[[1.0, 1.0]; 5], &s).is_err());
    }

    #[test]
    fn grid_matches_brute_force() {
        let mut rng = XorShift(5);
        for dim in [1usize, 2, 3, 5] {
            let pts: Vec<Vec<f64>> = (0..700)
                .map(|_| {
                    (0..dim)
                        .map(|i| rng.next_f64() * (1.0 + i as f64) * TAU)
                        .collect()
                })
                .collect();
            for metric in [Metric::Euclidean, Metric::Max] {
                for periodic in [vec![], vec![PeriodicComponent::angle(0)]] {
                    for r_max in [None, Some(0.3), Some(2.5)] {
                        let s = CorrelationSettings {
                            metric,
                            periodic: periodic.clone(),
                            radii: RadiusGrid {
                                r_max,
                                decades: 2.0,
                                per_decade: 5,
                                ..Default::default()
                            },
                            ..Default::default()
                        };
                        let sum = correlation_sum(&pts, &s).unwrap();
                        let bf = brute_force(&pts, &s, &sum.radii);
                        assert_eq!(
                            sum.pair_counts, bf,
                            "dim {dim} {metric:?} {periodic:?} {r_max:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn periodic_coordinates_wrap() {
        // Points near θ = ±π are close on the circle, far on the line.
        let pts = [[3.1, 0.0], [-3.1, 0.0], [0.0, 5.0]];
        let s = CorrelationSettings {
            periodic: vec![PeriodicComponent::angle(0)],
            radii: RadiusGrid {
                r_max: Some(1.0),
                ..Default::default()
            },
            ..Default::default()
        };
        let sum = correlation_sum(&pts, &s).unwrap();
        assert_eq!(*sum.pair_counts.last().unwrap(), 1);
        let plain = CorrelationSettings {
            periodic: vec![],
            ..s
        };
        assert_eq!(
            *correlation_sum(&pts, &plain)
                .unwrap()
                .pair_counts
                .last()
                .unwrap(),
            0
        );
    }

    #[test]
    fn angles_across_the_branch_cut() {
        // A 1-D set on the circle, clustered around θ = ±π: only the periodic
        // distance sees one arc rather than two distant pieces.
        let mut rng = XorShift(8);
        let pts: Vec<[f64; 2]> = (0..5000)
            .map(|_| {
                let t = rng.next_f64() - 0.5;
                [
                    crate::analysis::angle::wrap_angle(std::f64::consts::PI + t),
                    0.3 * t,
                ]
            })
            .collect();
        let s = CorrelationSettings {
            periodic: vec![PeriodicComponent::angle(0)],
            ..Default::default()
        };
        let e = correlation_exponent(&pts, &s).unwrap();
        let f = fitted("arc across ±π", &e);
        assert!((f.exponent - 1.0).abs() < 0.05, "{f:?}");
        // Diameter: the arc is 1 rad long in θ, not 2π.
        let d = e.sum.as_ref().unwrap().diameter;
        assert!(d < 3.5, "{d}");
    }

    #[test]
    fn full_range_saturates_at_paper_normalisation() {
        let mut rng = XorShift(6);
        let pts: Vec<[f64; 3]> = (0..500)
            .map(|_| [rng.next_f64(), rng.next_f64(), rng.next_f64()])
            .collect();
        let sum = correlation_sum(&pts, &CorrelationSettings::default()).unwrap();
        let n = pts.len() as f64;
        assert!((sum.correlation.last().unwrap() - (n - 1.0) / n).abs() < 1e-12);
        assert!(!sum.r_max_from_pair_budget);
    }

    #[test]
    fn large_sets_use_the_pair_budget() {
        let pts = henon(100_000);
        let t = std::time::Instant::now();
        let e = correlation_exponent(&pts, &CorrelationSettings::default()).unwrap();
        let elapsed = t.elapsed();
        let sum = e.sum.as_ref().unwrap();
        assert!(sum.r_max_from_pair_budget);
        let counted = *sum.pair_counts.last().unwrap();
        assert!(counted > 5_000_000 && counted < 150_000_000, "{counted}");
        let f = fitted("henon 1e5", &e);
        assert!((f.exponent - 1.22).abs() < 0.05, "{f:?}");
        eprintln!(
            "henon 1e5: nu = {:.4} ± {:.4} (stderr {:.4}) over [{:.2e}, {:.2e}] ({} radii), \
             {} pairs counted, {} distances, {:?}",
            f.exponent,
            f.uncertainty,
            f.stderr,
            f.r_min,
            f.r_max,
            f.n_points,
            counted,
            sum.distance_evaluations,
            elapsed
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn correlation_is_monotone_and_bounded(
            pts in prop::collection::vec(prop::array::uniform3(-10.0f64..10.0), 3..120),
            max_norm in any::<bool>(),
            angle in any::<bool>(),
        ) {
            let s = CorrelationSettings {
                metric: if max_norm { Metric::Max } else { Metric::Euclidean },
                periodic: if angle { vec![PeriodicComponent::angle(1)] } else { vec![] },
                ..Default::default()
            };
            if let Ok(sum) = correlation_sum(&pts, &s) {
                prop_assert!(sum.correlation.windows(2).all(|w| w[0] <= w[1]));
                prop_assert!(sum.correlation.iter().all(|&c| (0.0..=1.0).contains(&c)));
            }
        }
    }
}
