//! The integrator kernels compiled for state dimensions up to
//! `MAX_SIZED_DIM` against the runtime-sized ones: every output bit equal —
//! trajectories (dense output), step counts and work counters, tangent
//! columns, Lyapunov spectra — on the models in use, and `reproduce` files
//! byte for byte with `HYBRIDSIM_KERNELS=runtime`.

use hybridsim::analysis::{lyapunov_spectrum, LyapunovSettings};
use hybridsim::integrate::rosenbrock::Rodas5P;
use hybridsim::integrate::{
    integrate_to, make_stepper, sample_at, set_sized_kernels, sized_kernels, uniform_times, Solver,
    StepStats, Stepper, StepperOptions, Tolerances, MAX_SIZED_DIM,
};
use hybridsim::models::{ControllerKind, DuffingParameters, Lorenz, Parameters};
use hybridsim::System;
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;

/// The kernel switch is process-wide: the tests that flip it take turns.
static SWITCH: Mutex<()> = Mutex::new(());

/// `f` with the sized kernels, then with the runtime-sized ones.
fn both_paths<T>(f: impl Fn() -> T) -> (T, T) {
    let _turn = SWITCH.lock().unwrap_or_else(|e| e.into_inner());
    set_sized_kernels(true);
    let sized = f();
    set_sized_kernels(false);
    let runtime = f();
    set_sized_kernels(true);
    (sized, runtime)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn options(tol: f64) -> StepperOptions {
    StepperOptions {
        tolerances: Tolerances {
            rtol: tol,
            atol: tol,
        },
        ..StepperOptions::default()
    }
}

/// What one integration produced, bit for bit.
#[derive(Debug, PartialEq)]
struct Run {
    /// Whether the Rodas5P stepper ran on the sized kernels.
    sized: bool,
    samples: Vec<u64>,
    end: Vec<u64>,
    stats: StepStats,
}

/// Rodas5P from `y0` with `k` tangent columns (the first `k` unit vectors):
/// samples by dense output every `dt` up to `t_end`, then the final state and
/// tangent.
fn rodas<S: System>(sys: &S, y0: &[f64], k: usize, t_end: f64, dt: f64) -> Run {
    let n = sys.dim();
    let mut tangent = vec![0.0; n * k];
    for c in 0..k {
        tangent[c * n + c] = 1.0;
    }
    let mut st = Rodas5P::new(sys, 0.0, y0, &tangent, options(1e-7)).unwrap();
    let sized = st.method().uses_sized_kernels();
    let traj = sample_at(&mut st, &uniform_times(0.0, t_end, dt).unwrap()).unwrap();
    let mut end = bits(st.state());
    end.extend(bits(st.tangent()));
    Run {
        sized,
        samples: bits(&traj.y),
        end,
        stats: st.stats(),
    }
}

/// Any solver from `y0` to `t_end`, sampled every `dt`.
fn solver_run<S: System>(solver: Solver, sys: &S, y0: &[f64], t_end: f64, dt: f64) -> Run {
    let mut st = make_stepper(solver, sys, 0.0, y0, &[], options(1e-7)).unwrap();
    let traj = sample_at(st.as_mut(), &uniform_times(0.0, t_end, dt).unwrap()).unwrap();
    Run {
        sized: sized_kernels(),
        samples: bits(&traj.y),
        end: bits(st.state()),
        stats: st.stats(),
    }
}

/// The whole spectrum as JSON (exponents, standard errors, history, final
/// state, counters): shortest round-trip decimals, so equal text is equal bits.
fn spectrum<S: System>(sys: &S, y0: &[f64], settings: &LyapunovSettings) -> String {
    serde_json::to_string(&lyapunov_spectrum(sys, 0.0, y0, settings).unwrap()).unwrap()
}

fn short_spectrum(t_end: f64, tangent_error_control: bool) -> LyapunovSettings {
    LyapunovSettings {
        transient: 0.2 * t_end,
        t_end,
        blocks: 4,
        tangent_error_control,
        ..LyapunovSettings::default()
    }
}

/// Trajectory with and without tangent columns, sized and runtime, equal;
/// the sized run really was sized when `n ≤ MAX_SIZED_DIM`.
fn assert_rodas_paths_agree<S: System>(name: &str, sys: &S, y0: &[f64], t_end: f64) {
    let n = sys.dim();
    for k in [0, 1, n] {
        let (sized, runtime) = both_paths(|| rodas(sys, y0, k, t_end, 0.25));
        assert_eq!(sized.sized, n <= MAX_SIZED_DIM, "{name}, k = {k}");
        assert!(!runtime.sized, "{name}, k = {k}");
        assert!(sized.stats.accepted > 20, "{name}: {:?}", sized.stats);
        assert_eq!(sized.stats, runtime.stats, "{name}, k = {k}");
        assert_eq!(sized.samples, runtime.samples, "{name}, k = {k}: samples");
        assert_eq!(
            sized.end, runtime.end,
            "{name}, k = {k}: end state and tangent"
        );
    }
}

#[test]
fn hybrid_pendulum_is_bit_identical_on_both_kernel_paths() {
    let p = Parameters {
        mu_bar: 1.2,
        ..Parameters::default()
    };
    let sys = p.hybrid().unwrap();
    assert_eq!(sys.dim(), 5);
    let y0 = sys.initial_state(0.3, 0.0);
    assert_rodas_paths_agree("hybrid", &sys, &y0, 40.0);
    // Every adaptive solver shares the error norm.
    for solver in [Solver::Stiff, Solver::Dp5, Solver::Exp, Solver::Exprb] {
        let (a, b) = both_paths(|| solver_run(solver, &sys, &y0, 20.0, 0.5));
        assert_eq!(a.stats, b.stats, "{solver}");
        assert_eq!((&a.samples, &a.end), (&b.samples, &b.end), "{solver}");
    }
    // The Lyapunov spectrum (discrete QR), with and without the tangent in the norm.
    for control in [true, false] {
        let (a, b) = both_paths(|| spectrum(&sys, &y0, &short_spectrum(60.0, control)));
        assert!(a.contains("\"exponents\""), "{a}");
        assert_eq!(a, b, "tangent error control {control}");
    }
}

#[test]
fn reference_pendulum_is_bit_identical_on_both_kernel_paths() {
    let sys = Parameters::default().reference().unwrap();
    assert_eq!(sys.dim(), 2);
    let y0 = [0.3, 0.0];
    assert_rodas_paths_agree("reference", &sys, &y0, 60.0);
    let (a, b) = both_paths(|| spectrum(&sys, &y0, &short_spectrum(100.0, true)));
    assert_eq!(a, b);
}

#[test]
fn duffing_hybrid_is_bit_identical_on_both_kernel_paths() {
    let sys = DuffingParameters::default().hybrid().unwrap();
    let n = sys.dim();
    let mut y0 = vec![0.0; n];
    y0[0] = 0.5;
    assert_rodas_paths_agree("Duffing hybrid", &sys, &y0, 40.0);
    let (a, b) = both_paths(|| spectrum(&sys, &y0, &short_spectrum(60.0, true)));
    assert_eq!(a, b);
}

#[test]
fn pid_and_pade_delay_hybrid_is_bit_identical_on_both_kernel_paths() {
    let p = Parameters {
        controller: ControllerKind::Pid,
        k_d: 0.2,
        n_d: 40.0,
        delay: 2e-4,
        pade_order: 4.0,
        ..Parameters::default()
    };
    let sys = p.hybrid().unwrap();
    let n = sys.dim();
    assert!((9..=MAX_SIZED_DIM).contains(&n), "dimension {n}");
    let y0 = sys.initial_state(0.3, 0.0);
    assert_rodas_paths_agree("PID + Padé hybrid", &sys, &y0, 20.0);
    let (a, b) = both_paths(|| spectrum(&sys, &y0, &short_spectrum(20.0, true)));
    assert_eq!(a, b);
}

#[test]
fn lorenz_is_bit_identical_on_both_kernel_paths() {
    let sys = Lorenz::default();
    let y0 = [1.0, 1.0, 20.0];
    assert_rodas_paths_agree("Lorenz", &sys, &y0, 10.0);
    let (a, b) = both_paths(|| spectrum(&sys, &y0, &short_spectrum(20.0, true)));
    assert_eq!(a, b);
}

/// `n` uncoupled decays `y_i' = −(i + 1) y_i`, of any dimension.
struct Decays(usize);

impl System for Decays {
    fn dim(&self) -> usize {
        self.0
    }
    fn rhs(&self, _tau: f64, y: &[f64], dydt: &mut [f64]) {
        for (i, (d, v)) in dydt.iter_mut().zip(y).enumerate() {
            *d = -((i + 1) as f64) * v;
        }
    }
    fn jacobian(&self, _tau: f64, _y: &[f64], jac: &mut [f64]) {
        let n = self.0;
        jac.iter_mut().for_each(|x| *x = 0.0);
        for i in 0..n {
            jac[i * n + i] = -((i + 1) as f64);
        }
    }
}

#[test]
fn systems_beyond_the_sized_dimensions_run_on_the_runtime_kernels() {
    let n = MAX_SIZED_DIM + 1;
    let sys = Decays(n);
    let y0 = vec![1.0; n];
    let (sized, runtime) = both_paths(|| rodas(&sys, &y0, 0, 2.0, 0.5));
    assert!(!sized.sized && !runtime.sized);
    assert_eq!(sized, runtime);
    // And they are still integrated right: y_i(2) = e^{−2(i+1)}.
    let set = |sized_on: bool| {
        let _turn = SWITCH.lock().unwrap_or_else(|e| e.into_inner());
        set_sized_kernels(sized_on);
        let mut st = Rodas5P::new(&sys, 0.0, &y0, &[], options(1e-9)).unwrap();
        set_sized_kernels(true);
        integrate_to(&mut st, 2.0).unwrap();
        st.state().to_vec()
    };
    for (i, y) in set(true).iter().enumerate() {
        let exact = (-2.0 * (i + 1) as f64).exp();
        assert!((y - exact).abs() < 1e-8, "component {i}: {y} vs {exact}");
    }
    // The same user system at a sized dimension takes the sized path.
    let (small, small_runtime) = both_paths(|| rodas(&Decays(7), &[1.0; 7], 0, 2.0, 0.5));
    assert!(small.sized && !small_runtime.sized);
    assert_eq!(small.samples, small_runtime.samples);
}

const BIN: &str = env!("CARGO_BIN_EXE_hybridsim");

/// Every file of `dir` except run.json (wall times) and the journal (its line
/// order follows the threads), by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), p))
        .filter(|(n, _)| n != "run.json" && n != "journal.jsonl" && !n.starts_with('.'))
        .map(|(n, p)| (n, std::fs::read(p).unwrap()))
        .collect();
    files.sort();
    files
}

#[test]
fn reproduce_writes_the_same_bytes_with_runtime_kernels() {
    let dir = tempfile::tempdir().unwrap();
    let run = |kernels: &str, out: &Path| {
        let o = Command::new(BIN)
            .env("HYBRIDSIM_KERNELS", kernels)
            .args(["reproduce", "--quick", "--solver", "stiff", "--only"])
            .arg("fig08,fig19")
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        outputs(out)
    };
    let sized = run("sized", &dir.path().join("sized"));
    let runtime = run("runtime", &dir.path().join("runtime"));
    let names: Vec<&str> = sized.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.contains(&"results.json"), "{names:?}");
    assert!(names.iter().any(|n| n.ends_with(".csv")), "{names:?}");
    for ((name, a), (other, b)) in sized.iter().zip(&runtime) {
        assert_eq!(name, other);
        assert!(a == b, "{name} differs between the kernel paths");
    }
    assert_eq!(sized.len(), runtime.len());
}

#[test]
fn an_unknown_kernel_choice_is_a_usage_error() {
    let o = Command::new(BIN)
        .env("HYBRIDSIM_KERNELS", "fast")
        .args(["params"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(
        stderr.trim_end(),
        "error: HYBRIDSIM_KERNELS must be `sized` or `runtime`, not `fast`"
    );
    assert!(o.stdout.is_empty());
}
