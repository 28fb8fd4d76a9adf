//! Builders of the two showcase design studies' figures (ours, not the
//! paper's): the verdict map over μ̄ × Ki and the rotation basin map.

use super::FigureEntry;
use crate::models::Parameters;
use crate::output::plot::cell_edges;
use crate::output::plot::{CategoryGrid, Figure, Panel};
use crate::output::study::ERR_LAMBDA1_LEVEL;
use crate::study::basin::{Attractor, BasinMap, StopReason, SETTLED_REPEATS};
use crate::study::run::Verdict;
use crate::study::showcase::ShowcaseVerdict;

/// Categories of the verdict map, in palette order: the paper's cases with
/// both chaotic split at `err_λ1 = 0.2` (Fig. 15's threshold).
const VERDICT_CATEGORIES: [&str; 6] = [
    "both periodic",
    "both chaotic, err_λ₁ < 0.2",
    "both chaotic, err_λ₁ ≥ 0.2",
    "mismatch",
    "undetermined",
    "failed",
];

/// The verdict map: the paper's case at each (μ̄, Ki), both-chaotic points
/// split by err_λ1 against 0.2.
pub(super) fn verdict_figure(v: &ShowcaseVerdict, caption: &str) -> FigureEntry {
    let (x, y) = (&v.spec.axes[0].values, &v.spec.axes[1].values);
    let (xe, ye) = (cell_edges(x), cell_edges(y));
    let (nx, ny) = (x.len(), y.len());
    let mut cells = vec![None; nx * ny];
    let mut counts = [0usize; 6];
    for p in &v.points {
        let (i, j) = v.spec.cell_of(p.index);
        let k = match p.verdict() {
            Verdict::BothPeriodic => 0,
            Verdict::BothChaotic => match p.err_lambda1 {
                Some(e) if e < ERR_LAMBDA1_LEVEL => 1,
                _ => 2,
            },
            Verdict::Mismatch => 3,
            Verdict::Undetermined => 4,
            Verdict::Failed => 5,
        };
        counts[k] += 1;
        cells[j * nx + i] = Some(k);
    }
    let grid = CategoryGrid {
        x_extent: (xe[0], xe[nx]),
        y_extent: (ye[0], ye[ny]),
        nx,
        ny,
        cells,
        categories: VERDICT_CATEGORIES.iter().map(|s| s.to_string()).collect(),
        colours: crate::output::plot::VERDICT_COLOURS.to_vec(),
        columns: Vec::new(),
    };
    let total = v.points.len().max(1) as f64;
    let shares: Vec<String> = VERDICT_CATEGORIES
        .iter()
        .zip(counts)
        .map(|(name, n)| format!("{name} {:.1} %", 100.0 * n as f64 / total))
        .collect();
    let r = &v.spec.run;
    FigureEntry {
        figure: Figure::single(
            "study_verdict",
            "Verdict of the hybrid test over μ̄ × Kᵢ (ours)",
            Panel::grid("μ̄", "Kᵢ", grid),
        ),
        caption: caption.into(),
        notes: format!(
            "{nx} × {ny} points (μ̄ from {} to {}, Ki from {} to {}), each the λ1 sweeps' per-point analysis of both systems: τ to {} after a transient of {}, {} solver, 2 exponents, classification from the section of the same run; err_λ1 = |λ1 − λ̂1|/|λ1| (Eq. 31). Shares: {}. The same map with heat maps of λ1 and err_λ1: `hybridsim study` (README, Design studies).",
            x[0],
            x[nx - 1],
            y[0],
            y[ny - 1],
            r.t_end,
            r.transient,
            r.solver,
            shares.join(", ")
        ),
    }
}

/// Categories of the rotation basin map, in palette order.
const ROTATION_CATEGORIES: [&str; 4] = [
    "same direction",
    "opposite rotation",
    "periodic, other directions",
    "not both periodic",
];

/// Where the two pendulums, started rigid at (θ0, θ0′), settle on periodic
/// motions of the same or the opposite direction.
pub(super) fn rotation_basin_figure(b: &BasinMap<Parameters>, caption: &str) -> FigureEntry {
    let (nx, ny) = (b.settings.n_theta, b.settings.n_omega);
    let cells: Vec<Option<usize>> = b
        .cells
        .iter()
        .map(|c| {
            Some(if c.same_direction() {
                0
            } else if c.opposite_rotation() {
                1
            } else if c.reference.is_periodic() && c.hybrid.is_periodic() {
                2
            } else {
                3
            })
        })
        .collect();
    let grid = CategoryGrid {
        x_extent: b.settings.theta_range,
        y_extent: b.settings.omega_range,
        nx,
        ny,
        cells,
        categories: ROTATION_CATEGORIES.iter().map(|s| s.to_string()).collect(),
        colours: Vec::new(),
        columns: if b.settings.early_stop {
            let reference: Vec<&Attractor> = b.cells.iter().map(|c| &c.reference).collect();
            let hybrid: Vec<&Attractor> = b.cells.iter().map(|c| &c.hybrid).collect();
            let mut columns = stop_columns("reference_", &reference);
            columns.extend(stop_columns("hybrid_", &hybrid));
            columns
        } else {
            Vec::new()
        },
    };
    FigureEntry {
        figure: Figure::single(
            "study_basin",
            format!(
                "Same or opposite rotation from (θ0, θ0′), μ̄ = {} (ours)",
                b.parameters.mu_bar
            ),
            Panel::grid("θ0", "θ0′", grid),
        ),
        caption: caption.into(),
        notes: format!(
            "{nx} × {ny} rigid initial states; each system run {} forcing periods of transient and classified on the next {} (as the basin map). Both periodic in the same direction: {:.1} %; opposite rotation (the paper's μ̄ = 1.114 case): {:.1} %; {} failed integrations.{}",
            b.settings.transient_periods,
            b.settings.tail_periods,
            100.0 * b.same_direction,
            100.0 * b.opposite_rotation,
            b.failures,
            stop_note(b)
        ),
    }
}

/// The CSV columns `<prefix>stopped_at` (forcing periods integrated) and
/// `<prefix>stop_reason` of a basin map's runs, one per cell.
pub(super) fn stop_columns(prefix: &str, runs: &[&Attractor]) -> Vec<(String, Vec<String>)> {
    vec![
        (
            format!("{prefix}stopped_at"),
            runs.iter().map(|a| a.stopped_at.to_string()).collect(),
        ),
        (
            format!("{prefix}stop_reason"),
            runs.iter()
                .map(|a| a.stop_reason.as_str().to_string())
                .collect(),
        ),
    ]
}

/// A basin map's sentence on its early stops (empty for full-horizon runs).
pub(super) fn stop_note<M>(b: &BasinMap<M>) -> String {
    if !b.settings.early_stop {
        return String::new();
    }
    let runs: Vec<&Attractor> = b
        .cells
        .iter()
        .flat_map(|c| [&c.reference, &c.hybrid])
        .collect();
    let settled = runs
        .iter()
        .filter(|a| a.stop_reason == StopReason::Periodic)
        .count();
    let periods: usize = runs.iter().map(|a| a.stopped_at).sum();
    let cap = b.settings.transient_periods + b.settings.tail_periods - 1;
    format!(
        " A run stops once its section has settled: each of its last max({SETTLED_REPEATS}, 2n) points repeats the point n periods earlier within {}, with the same whole turns, the distances not growing; it is labelled as its tail continued on that period-n cycle would be. {settled} of {} runs stopped so, on average after {:.1} of {cap} forcing periods (stopped_at, stop_reason in the CSV; reproduce --full-horizon runs every one to the cap).",
        crate::models::registry::short(b.settings.classify.tolerance),
        runs.len(),
        periods as f64 / runs.len().max(1) as f64,
    )
}
