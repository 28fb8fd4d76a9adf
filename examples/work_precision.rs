//! Work–precision of Dormand–Prince 5(4) against Rodas5P on the paper's hybrid
//! pendulum, side by side, and a prototype of per-component error weighting.
//!
//! ```text
//! cargo run --release --example work_precision -- [--out bench/RESULTS-solvers.md] [--quick]
//! ```
//!
//! For μ̄ = 0.7 (periodic) and μ̄ = 1.2 (chaotic), from the rest state:
//! - a tight reference by both solvers at rtol = atol = 1e-12, checked against
//!   each other;
//! - for rtol = atol ∈ {1e-5, …, 1e-10} and each solver: the max and final
//!   error of (θc, θc', θp, θp') against the reference on the accuracy horizon,
//!   and the work (accepted/rejected steps, RHS evaluations, best-of-3 wall
//!   time, the two solvers interleaved) over τ ∈ [0, 1000];
//! - the ratio of work at **equal accuracy**: log-work interpolated linearly in
//!   log-error between tolerances.
//!
//! The accuracy horizon is τ = 1000 for the periodic case. For the chaotic case
//! two trajectories separate like `e^{λ1 τ}` (λ1 ≈ 0.2), so past τ ≈ 150 any
//! two integrations — including the two references — differ by O(1) and an
//! error "at τ = 1000" measures nothing but chaos; accuracy is taken on
//! τ ∈ [0, 50] there (amplification ≲ e^{10}), while work is still counted on
//! τ ∈ [0, 1000].
//!
//! Per-component weighting (prototype, no library change): integrating the
//! rescaled system `z = D⁻¹ y`, `D = diag(1, 1, 1, 1, s)`, is the same method on
//! the same trajectory (both methods are affine-invariant; Rodas5P uses the
//! exact Jacobian `D⁻¹ J D`), but the error norm then sees θp'' with the
//! absolute tolerance `s · atol`: `s = 1` is the default norm, large `s` removes
//! θp'' from the norm.

use hybridsim::integrate::{
    make_stepper, sample_at, uniform_times, Solver, StepStats, StepperOptions, Tolerances,
};
use hybridsim::models::{HybridPendulum, Parameters};
use hybridsim::System;
use std::fmt::Write as _;
use std::time::Instant;

/// The system in the variables `z = D⁻¹ y` (`D = diag(scale)`).
struct Scaled<'a, S: System> {
    inner: &'a S,
    scale: Vec<f64>,
}

impl<S: System> Scaled<'_, S> {
    fn to_y(&self, z: &[f64]) -> Vec<f64> {
        z.iter().zip(&self.scale).map(|(z, s)| z * s).collect()
    }
}

impl<S: System> System for Scaled<'_, S> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn rhs(&self, tau: f64, z: &[f64], dzdt: &mut [f64]) {
        self.inner.rhs(tau, &self.to_y(z), dzdt);
        for (d, s) in dzdt.iter_mut().zip(&self.scale) {
            *d /= s;
        }
    }
    fn jacobian(&self, tau: f64, z: &[f64], jac: &mut [f64]) {
        let n = self.dim();
        self.inner.jacobian(tau, &self.to_y(z), jac);
        for i in 0..n {
            for j in 0..n {
                jac[i * n + j] *= self.scale[j] / self.scale[i];
            }
        }
    }
    fn time_derivative(&self, tau: f64, z: &[f64], dfdt: &mut [f64]) {
        self.inner.time_derivative(tau, &self.to_y(z), dfdt);
        for (d, s) in dfdt.iter_mut().zip(&self.scale) {
            *d /= s;
        }
    }
    fn state_names(&self) -> Vec<String> {
        self.inner.state_names()
    }
}

/// Components compared: θc, θc', θp, θp' (θp'' is the interface's internal state).
const COMPARED: usize = 4;

/// One integration: samples every 1 on the accuracy horizon, work to `t_work`.
struct Run {
    /// Samples `(θc, θc', θp, θp', θp'')` at τ = 0, 1, …, t_acc.
    samples: Vec<Vec<f64>>,
    /// Work over [0, t_work] (includes the accuracy horizon).
    stats: StepStats,
    /// Wall time over [0, t_work], seconds.
    secs: f64,
}

fn run(
    sys: &HybridPendulum,
    solver: Solver,
    tol: f64,
    alpha_scale: f64,
    t_acc: f64,
    t_work: f64,
) -> Run {
    let scaled = Scaled {
        inner: sys,
        scale: vec![1.0, 1.0, 1.0, 1.0, alpha_scale],
    };
    let options = StepperOptions {
        tolerances: Tolerances {
            rtol: tol,
            atol: tol,
        },
        ..StepperOptions::default()
    };
    let y0 = sys.initial_state(0.0, 0.0);
    let mut times = uniform_times(0.0, t_acc, 1.0).expect("grid");
    if t_work > t_acc {
        times.push(t_work);
    }
    let start = Instant::now();
    let traj = if alpha_scale == 1.0 {
        let mut st = make_stepper(solver, sys, 0.0, &y0, &[], options).expect("stepper");
        sample_at(st.as_mut(), &times).expect("integration")
    } else {
        let mut st = make_stepper(solver, &scaled, 0.0, &y0, &[], options).expect("stepper");
        sample_at(st.as_mut(), &times).expect("integration")
    };
    let secs = start.elapsed().as_secs_f64();
    let samples = traj
        .iter()
        .take_while(|(t, _)| *t <= t_acc)
        .map(|(_, z)| scaled.to_y(z))
        .collect();
    Run {
        samples,
        stats: traj.stats,
        secs,
    }
}

/// `(max over samples, at the last sample)` of the largest |Δ| among θc, θc', θp, θp'.
fn errors(a: &[Vec<f64>], b: &[Vec<f64>]) -> (f64, f64) {
    let per_sample: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| {
            (0..COMPARED)
                .map(|i| (x[i] - y[i]).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    (
        per_sample.iter().copied().fold(0.0, f64::max),
        *per_sample.last().unwrap_or(&0.0),
    )
}

/// One row of the work–precision table.
struct Point {
    tol: f64,
    max_err: f64,
    final_err: f64,
    stats: StepStats,
    secs: f64,
}

impl Point {
    fn steps(&self) -> f64 {
        (self.stats.accepted + self.stats.rejected) as f64
    }
}

/// Work at accuracy `err` on the curve `points`, log-log linear between the two
/// neighbouring tolerances, using only points whose error is above `floor`
/// (3× the disagreement of the two references: below it the error is not
/// measurable).
///
/// `Exact` inside the measured range; `AtLeast(min work)` for an error looser
/// than every measured one when `floor_bound` holds (a solver whose work no
/// longer falls with the tolerance — DP5 at its stability limit — cannot reach
/// a looser accuracy with less work); `None` otherwise.
fn work_at(
    points: &[Point],
    err: f64,
    floor: f64,
    floor_bound: bool,
    work: impl Fn(&Point) -> f64,
) -> Option<Work> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.max_err > floor)
        .map(|p| (p.max_err.ln(), work(p).ln()))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let x = err.ln();
    let inside = pts.windows(2).find_map(|w| {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        if x >= x0 && x <= x1 {
            let f = if x1 > x0 { (x - x0) / (x1 - x0) } else { 0.0 };
            Some(Work::Exact((y0 + f * (y1 - y0)).exp()))
        } else {
            None
        }
    });
    match (inside, pts.last()) {
        (Some(w), _) => Some(w),
        (None, Some(&(x_max, _))) if floor_bound && x > x_max => {
            let min = points.iter().map(&work).fold(f64::INFINITY, f64::min);
            Some(Work::AtLeast(min))
        }
        _ => None,
    }
}

/// Interpolated work, or a lower bound on it.
#[derive(Clone, Copy)]
enum Work {
    Exact(f64),
    AtLeast(f64),
}

impl Work {
    fn value(self) -> f64 {
        match self {
            Work::Exact(v) | Work::AtLeast(v) => v,
        }
    }
    fn prefix(self) -> &'static str {
        match self {
            Work::Exact(_) => "",
            Work::AtLeast(_) => "≥ ",
        }
    }
}

/// Measure `(solver, alpha_scale)` configurations at each tolerance, best of
/// `reps` wall times with the configurations interleaved.
fn measure(
    sys: &HybridPendulum,
    configs: &[(Solver, f64)],
    tols: &[f64],
    reference: &[Vec<f64>],
    t_acc: f64,
    t_work: f64,
    reps: usize,
) -> Vec<Vec<Point>> {
    let mut out: Vec<Vec<Point>> = configs.iter().map(|_| Vec::new()).collect();
    for &tol in tols {
        let mut best: Vec<Option<Run>> = configs.iter().map(|_| None).collect();
        for _ in 0..reps {
            for (c, &(solver, scale)) in configs.iter().enumerate() {
                let r = run(sys, solver, tol, scale, t_acc, t_work);
                if best[c].as_ref().is_none_or(|b| r.secs < b.secs) {
                    best[c] = Some(r);
                }
            }
        }
        for (c, r) in best.into_iter().enumerate() {
            let r = r.expect("at least one repetition");
            let (max_err, final_err) = errors(&r.samples, reference);
            out[c].push(Point {
                tol,
                max_err,
                final_err,
                stats: r.stats,
                secs: r.secs,
            });
        }
    }
    out
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let nproc = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("nproc = {nproc}, CPU: {cpu}")
}

fn date() -> String {
    std::process::Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|| "unknown".into())
}

fn table(md: &mut String, name: &str, points: &[Point]) {
    let _ = writeln!(md, "\n**{name}**\n");
    let _ = writeln!(
        md,
        "| tol | max err | final err | accepted | rejected | RHS evals | Jacobians | wall (ms) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for p in points {
        let _ = writeln!(
            md,
            "| {:.0e} | {:.2e} | {:.2e} | {} | {} | {} | {} | {:.1} |",
            p.tol,
            p.max_err,
            p.final_err,
            p.stats.accepted,
            p.stats.rejected,
            p.stats.rhs_evals,
            p.stats.jacobian_evals,
            1e3 * p.secs
        );
    }
}

/// Ratios of steps and wall time at the accuracies `b` reached: `a / b`, or
/// `b / a` with `invert` (so that the ratio always reads "DP5 ÷ Rodas5P" or
/// "default ÷ weighted").
fn equal_accuracy(
    md: &mut String,
    (a_name, a, a_floor_bound): (&str, &[Point], bool),
    (b_name, b): (&str, &[Point]),
    floor: f64,
    invert: bool,
) {
    let _ = writeln!(
        md,
        "\nAt equal accuracy ({a_name}'s work interpolated, log-log linear between its tolerances, \
         at the error {b_name} reached{}; — outside {a_name}'s measured range; \
         * error below 3× the reference disagreement, not used):\n",
        if a_floor_bound {
            format!("; ≥: looser than any {a_name} result, bounded by {a_name}'s least work over all tolerances")
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        md,
        "| {b_name} tol | max err | {a_name} steps | {b_name} steps | steps ratio {r} | {a_name} ms | {b_name} ms | time ratio {r} |",
        r = if invert {
            format!("{b_name} ÷ {a_name}")
        } else {
            format!("{a_name} ÷ {b_name}")
        }
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let ratio = |x: f64, y: f64| if invert { y / x } else { x / y };
    for p in b {
        let usable = p.max_err > floor;
        let steps = work_at(a, p.max_err, floor, a_floor_bound, Point::steps).filter(|_| usable);
        let secs = work_at(a, p.max_err, floor, a_floor_bound, |q| q.secs).filter(|_| usable);
        let fmt = |v: Option<Work>, f: &dyn Fn(f64) -> String| {
            v.map_or("—".into(), |w| format!("{}{}", w.prefix(), f(w.value())))
        };
        let _ = writeln!(
            md,
            "| {:.0e} | {:.2e}{} | {} | {} | {} | {} | {:.1} | {} |",
            p.tol,
            p.max_err,
            if usable { "" } else { " *" },
            fmt(steps, &|s| format!("{s:.0}")),
            p.steps(),
            fmt(steps, &|s| format!("{:.1}", ratio(s, p.steps()))),
            fmt(secs, &|s| format!("{:.1}", 1e3 * s)),
            1e3 * p.secs,
            fmt(secs, &|s| format!("{:.2}", ratio(s, p.secs))),
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let chaotic_horizon: f64 = args
        .iter()
        .position(|a| a == "--chaotic-horizon")
        .and_then(|i| args.get(i + 1))
        .map_or(20.0, |v| v.parse().expect("--chaotic-horizon: a number"));
    let reps = if quick { 1 } else { 3 };
    let t_work = if quick { 200.0 } else { 1000.0 };
    let tols = [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10];
    let weight_scales = [1.0, 1e2, 1e4, 1e8];

    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Work–precision: DP5 vs Rodas5P on the hybrid pendulum\n"
    );
    let _ = writeln!(
        md,
        "Generated by `cargo run --release --example work_precision -- --out bench/RESULTS-solvers.md{}`\n\
         on {} ({}).\n",
        if quick { " --quick" } else { "" },
        date(),
        machine()
    );
    let _ = writeln!(
        md,
        "Paper baseline parameters, initial state all zeros, rtol = atol = tol. \
         Error = largest |Δ| among θc, θc', θp, θp' (unwrapped angles) against the \
         reference, sampled every Δτ = 1 on the accuracy horizon (max) and at its end (final). \
         Work = steps, RHS evaluations and wall time over τ ∈ [0, {t_work}] \
         (best of {reps}, solvers interleaved; sampling by dense output at every integer τ is included)."
    );

    for (mu_bar, t_acc) in [(0.7, t_work), (1.2, chaotic_horizon)] {
        let params = Parameters {
            mu_bar,
            ..Parameters::default()
        };
        let sys = params.hybrid().expect("baseline parameters");
        eprintln!("μ̄ = {mu_bar}: references");
        let ref_stiff = run(&sys, Solver::Stiff, 1e-12, 1.0, t_acc, t_acc);
        let ref_dp5 = run(&sys, Solver::Dp5, 1e-12, 1.0, t_acc, t_acc);
        let (ref_diff, ref_final) = errors(&ref_stiff.samples, &ref_dp5.samples);
        // The references over the full τ = 1000, to show what chaos does to them.
        let long = (t_acc < t_work).then(|| {
            let a = run(&sys, Solver::Stiff, 1e-12, 1.0, t_work, t_work);
            let b = run(&sys, Solver::Dp5, 1e-12, 1.0, t_work, t_work);
            errors(&a.samples, &b.samples)
        });
        let reference = ref_dp5.samples.clone();
        let alpha_max = reference.iter().map(|y| y[4].abs()).fold(0.0, f64::max);
        let omega_max = reference.iter().map(|y| y[3].abs()).fold(0.0, f64::max);

        eprintln!("μ̄ = {mu_bar}: solvers");
        let configs = [(Solver::Dp5, 1.0), (Solver::Stiff, 1.0)];
        let pts = measure(&sys, &configs, &tols, &reference, t_acc, t_work, reps);

        let _ = writeln!(
            md,
            "\n## μ̄ = {mu_bar} ({}), accuracy on τ ∈ [0, {t_acc}], work on τ ∈ [0, {t_work}]\n",
            if mu_bar < 1.0 { "periodic" } else { "chaotic" }
        );
        let _ = writeln!(
            md,
            "Reference: DP5 at 1e-12 ({} steps); Rodas5P at 1e-12 ({} steps) agrees to \
             {ref_diff:.1e} (max) / {ref_final:.1e} (at τ = {t_acc}).",
            ref_dp5.stats.accepted + ref_dp5.stats.rejected,
            ref_stiff.stats.accepted + ref_stiff.stats.rejected,
        );
        if let Some((m, f)) = long {
            let _ = writeln!(
                md,
                "Over τ ∈ [0, {t_work}] the two references differ by {m:.1e} (max) / {f:.1e} \
                 (at τ = {t_work}): the trajectories have separated (chaos), so no accuracy \
                 is measurable at that horizon."
            );
        }
        let _ = writeln!(
            md,
            "Scales on the reference: max |θp'| = {omega_max:.2}, max |θp''| = {alpha_max:.2}."
        );
        table(&mut md, "DP5", &pts[0]);
        table(&mut md, "Rodas5P", &pts[1]);
        let floor = 3.0 * ref_diff;
        equal_accuracy(
            &mut md,
            ("DP5", &pts[0], true),
            ("Rodas5P", &pts[1]),
            floor,
            false,
        );
        equal_accuracy(
            &mut md,
            ("Rodas5P", &pts[1], false),
            ("DP5", &pts[0]),
            floor,
            true,
        );

        eprintln!("μ̄ = {mu_bar}: weighting");
        let configs: Vec<(Solver, f64)> =
            weight_scales.iter().map(|&s| (Solver::Stiff, s)).collect();
        let wpts = measure(&sys, &configs, &tols, &reference, t_acc, t_work, reps);
        let _ = writeln!(
            md,
            "\n### Per-component weighting, Rodas5P (μ̄ = {mu_bar})\n\n\
             θp'' measured with atol = s · tol (s = 1: default norm; s = 1e8: θp'' effectively \
             out of the norm)."
        );
        for (c, &(_, s)) in configs.iter().enumerate().skip(1) {
            table(&mut md, &format!("Rodas5P, s = {s:.0e}"), &wpts[c]);
            equal_accuracy(
                &mut md,
                ("Rodas5P s = 1", &wpts[0], false),
                (&format!("s = {s:.0e}"), &wpts[c]),
                floor,
                false,
            );
        }
        let _ = writeln!(
            md,
            "\n**DP5 (default norm) against Rodas5P with θp'' out of the norm (s = 1e8)**"
        );
        let weighted = &wpts[weight_scales.len() - 1];
        equal_accuracy(
            &mut md,
            ("DP5", &pts[0], true),
            ("Rodas5P s = 1e8", weighted),
            floor,
            false,
        );
        equal_accuracy(
            &mut md,
            ("Rodas5P s = 1e8", weighted, false),
            ("DP5", &pts[0]),
            floor,
            true,
        );
        let configs = [(Solver::Dp5, 1e8)];
        let dpts = measure(&sys, &configs, &tols, &reference, t_acc, t_work, reps);
        table(&mut md, "DP5, s = 1e8", &dpts[0]);
    }
    print!("{md}");
    if let Some(path) = out {
        std::fs::write(&path, &md).expect("write results");
        eprintln!("wrote {path}");
    }
}
