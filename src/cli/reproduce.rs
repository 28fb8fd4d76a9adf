//! `hybridsim reproduce`: every figure of the paper, its data, and the report.

use super::args::UsageError;
use super::progress::Progress;
use anyhow::{Context, Result};
use clap::Args;
use hybridsim::integrate::Solver;
use hybridsim::output::plot::write_all;
use hybridsim::output::report::{write_html, write_markdown, Report, ReportSection};
use hybridsim::study::checkpoint::{Journal, JournalError, RunControl};
use hybridsim::study::figures::{claims, figures, numbers};
use hybridsim::study::reproduce::{reproduce_with, ReproduceSettings, FIGURE_IDS};
use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Flags of `reproduce`.
#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Output directory (created if missing).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Coarse preview: μ̄ step 0.1, short horizons (under a minute).
    #[arg(long)]
    quick: bool,
    /// Only these figures, comma-separated (fig6, fig06, figA22, a22, basin, …).
    #[arg(long, value_delimiter = ',')]
    only: Option<Vec<String>>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Integrator: `stiff` (default), `exp` (fastest; see the README on its accuracy) or `dp5` (the paper's method; slow on the stiff hybrid).
    #[arg(long, value_enum, default_value_t = super::args::SolverChoice::Stiff)]
    solver: super::args::SolverChoice,
    /// Discard an existing journal (`OUT/journal.jsonl`) instead of resuming
    /// from it; needed when the settings changed.
    #[arg(long)]
    fresh: bool,
}

/// Normalise a user's figure name to an id of [`FIGURE_IDS`].
fn figure_id(name: &str) -> Option<&'static str> {
    let n = name.trim().to_ascii_lowercase();
    let n = n
        .strip_prefix("fig")
        .unwrap_or(&n)
        .trim_start_matches(['.', '_']);
    let key = if let Some(a) = n.strip_prefix('a') {
        format!("figA{a}")
    } else if n == "basin" || n == "pid" {
        n.to_string()
    } else {
        format!("fig{:0>2}", n)
    };
    FIGURE_IDS.iter().copied().find(|id| *id == key)
}

pub fn run(a: ReproduceArgs) -> Result<()> {
    let start = Instant::now();
    let mut settings = if a.quick {
        ReproduceSettings::quick()
    } else {
        ReproduceSettings::default()
    };
    settings.solver = match a.solver {
        super::args::SolverChoice::Stiff => Solver::Stiff,
        super::args::SolverChoice::Dp5 => Solver::Dp5,
        super::args::SolverChoice::Exp => Solver::Exp,
    };
    if let Some(only) = &a.only {
        let mut set = BTreeSet::new();
        for name in only {
            let id = figure_id(name).ok_or_else(|| {
                UsageError(format!(
                    "unknown figure `{name}` in --only: expected one of {}",
                    FIGURE_IDS.join(", ")
                ))
            })?;
            set.insert(id.to_string());
        }
        settings.only = Some(set);
    }
    let jobs = super::jobs(a.jobs)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create output directory {}", a.out.display()))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start worker threads")?;
    let journal_path = a.out.join("journal.jsonl");
    let journal =
        Journal::open(&journal_path, &settings.run_key(), a.fresh).map_err(|e| match e {
            JournalError::SettingsChanged { .. } => anyhow::Error::new(UsageError(e.to_string())),
            e => anyhow::Error::new(e),
        })?;
    let journaled = journal.completed();
    // Ctrl-C: no new point starts; points in flight finish and are journaled.
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = Arc::clone(&interrupt);
        // A second handler cannot be installed (tests call `run` once per process).
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let control = RunControl {
        journal: Some(&journal),
        interrupt: Some(&interrupt),
    };
    let progress = Progress::new();
    let rep = pool.install(|| {
        reproduce_with(
            &settings,
            &|stage, done, total| progress.set_count(stage, done, total),
            control,
        )
    });
    progress.finish();
    if let Err(hybridsim::Error::Interrupted) = rep {
        return Err(
            anyhow::Error::new(hybridsim::Error::Interrupted).context(format!(
                "stopped by Ctrl-C with {} points in {} (rerun the same command to resume)",
                journaled + journal.written(),
                journal_path.display()
            )),
        );
    }
    let rep = rep?;
    if journal.reused() > 0 {
        eprintln!(
            "reused {} journaled points from {}",
            journal.reused(),
            journal_path.display()
        );
    }
    let (entries, fractions) = figures(&rep);
    let mut report = Report::new("hybridsim: reproduction of “Hybrid simulation theory for a classical nonlinear dynamical system”");
    report.summary = format!(
        "Every figure of the paper regenerated by `hybridsim reproduce{}` with the paper's parameters (Lc = 0.6, Ma = 0.5, γ = 0.1, γa = 25, Ka = 12.5, Kp = 10, Ω = 1; Ki = 3 unless stated). Each figure's data is in its CSV beside the SVG and PNG; all numbers are in results.json.",
        if a.quick { " --quick" } else { "" }
    );
    for e in &entries {
        let files = write_all(&e.figure, &a.out)?;
        report.sections.push(ReportSection::for_figure(
            &e.figure,
            e.caption.clone(),
            e.notes.clone(),
            &files,
            &a.out,
        )?);
    }
    report.numbers = numbers(&rep);
    report.claims = claims(&rep, &fractions);
    let s = &rep.settings;
    report.settings = vec![
        ("version".into(), env!("CARGO_PKG_VERSION").into()),
        ("solver".into(), s.solver.to_string()),
        (
            "tolerances".into(),
            format!(
                "rtol = {:e}, atol = {:e}",
                s.tolerances.rtol, s.tolerances.atol
            ),
        ),
        (
            "μ̄ grid".into(),
            format!(
                "{} to {} step {} ({} points)",
                s.mu_min,
                s.mu_max,
                s.mu_step,
                s.mu_grid().len()
            ),
        ),
        (
            "sweep runs".into(),
            format!(
                "τ to {}, transient {}, QR every T/{}, {} exponents",
                s.sweep.t_end, s.sweep.transient, s.sweep.intervals_per_period, s.sweep.exponents
            ),
        ),
        (
            "sections and compared exponents".into(),
            format!("τ from {} to {}", s.transient, s.section_t_end),
        ),
        (
            "L2 errors".into(),
            format!("τ = {}, trapezoid step {}", s.l2_time, s.l2_dt),
        ),
        ("Ki grid".into(), format!("{:?}", s.k_i_values)),
        (
            "initial state".into(),
            format!(
                "θ0 = {:.6}, θ0′ = {:.6} (both systems; hybrid interface derivatives 0)",
                s.initial.theta0, s.initial.omega0
            ),
        ),
        (
            "initial state, μ̄ = 1.114".into(),
            format!(
                "θ0 = {:.6}, θ0′ = {:.6}",
                s.initial_1114.theta0, s.initial_1114.omega0
            ),
        ),
        ("threads".into(), jobs.to_string()),
        (
            "run time".into(),
            format!("{:.1} s", start.elapsed().as_secs_f64()),
        ),
    ];
    for check in rep.solver_check.iter().flatten() {
        report.settings.push((
            format!("DP5 check, {} at μ̄ = {}", check.system, check.mu_bar),
            format!(
                "λ1 = {:.4} ± {:.4} ({}) vs {:.4} ± {:.4} (dp5); {} vs {}",
                check.lambda1_default.0,
                check.lambda1_default.1,
                s.solver,
                check.lambda1_dp5.0,
                check.lambda1_dp5.1,
                check.classification.0,
                check.classification.1
            ),
        ));
    }
    let failures = rep.failures();
    // Data (deterministic) and run metadata (timing, threads) are separate files.
    let results = serde_json::json!({
        "settings": rep.settings,
        "sweep_ki3": rep.sweep_ki3,
        "sweep_ki10": rep.sweep_ki10,
        "ki": rep.ki,
        "comparisons": rep.comparisons,
        "solver_check": rep.solver_check,
        "numbers": report.numbers,
        "claims": report.claims,
        "failures": failures.iter().map(|(study, point, reason)| serde_json::json!({ "study": study, "point": point, "reason": reason })).collect::<Vec<_>>(),
    });
    hybridsim::output::write_atomically(
        &a.out.join("results.json"),
        format!("{}\n", serde_json::to_string_pretty(&results)?).as_bytes(),
    )?;
    let stages: serde_json::Map<String, serde_json::Value> = rep
        .timings
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::json!(v)))
        .collect();
    let run = serde_json::json!({ "version": env!("CARGO_PKG_VERSION"), "threads": jobs, "wall_time_s": start.elapsed().as_secs_f64(), "quick": a.quick, "stage_wall_time_s": stages, "journal": { "path": journal_path, "points_reused": journal.reused(), "points_computed": journal.written() } });
    hybridsim::output::write_atomically(
        &a.out.join("run.json"),
        format!("{}\n", serde_json::to_string_pretty(&run)?).as_bytes(),
    )?;
    let html = write_html(&report, &a.out)?;
    write_markdown(&report, &a.out)?;
    eprintln!(
        "wrote {} figures and {} ({:.1} s)",
        entries.len(),
        html.display(),
        start.elapsed().as_secs_f64()
    );
    if !failures.is_empty() {
        // Everything else was written; the exit code says that points failed.
        return Err(anyhow::anyhow!(
            "{} point(s) failed and are recorded in results.json (first: {} {}: {})",
            failures.len(),
            failures[0].0,
            failures[0].1,
            failures[0].2
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::figure_id;

    #[test]
    fn figure_names_are_normalised() {
        assert_eq!(figure_id("fig6"), Some("fig06"));
        assert_eq!(figure_id("fig06"), Some("fig06"));
        assert_eq!(figure_id("6"), Some("fig06"));
        assert_eq!(figure_id("figA22"), Some("figA22"));
        assert_eq!(figure_id("a22"), Some("figA22"));
        assert_eq!(figure_id("basin"), Some("basin"));
        assert_eq!(figure_id("PID"), Some("pid"));
        assert_eq!(figure_id("fig99"), None);
    }
}
