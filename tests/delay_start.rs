//! The two delay models start from one history, end to end: `simulate
//! --delay` (the delay's Padé approximant in the ODE hybrid) and the same
//! with `--delay-model exact` (the delay differential equation) both begin
//! from a rig at rest before τ = 0, so they differ by Padé's approximation
//! error only. That error shrinks with the Padé order and dies out with the
//! start's transient.
//!
//! The rigid start of the Padé states, the other candidate, put the two
//! 1.9·10⁻² apart in θc at τd = 0.05 (9·10⁻² at τd = 0.2), whatever the Padé order.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_hybridsim");

/// The hybrid's rows `(τ, θc, θc′, θp, θp′, …)` of `simulate` on τ ∈ [0, 5].
fn hybrid_rows(args: &[&str]) -> Vec<Vec<f64>> {
    let o = Command::new(BIN)
        .args([
            "simulate", "--system", "hybrid", "--t-end", "5", "--dt-out", "0.01",
        ])
        .args(["--solver", "stiff", "--rtol", "1e-12", "--atol", "1e-12"])
        .args(args)
        .output()
        .expect("binary runs");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("tau"))
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect()
}

/// `max |exact − Padé|` of column `c` over the rows with `τ ≥ from`, for
/// each Padé order.
fn differences(case: &[&str], c: usize, from: f64, orders: &[usize]) -> Vec<f64> {
    let mut exact_args = case.to_vec();
    exact_args.extend(["--delay-model", "exact"]);
    let exact = hybrid_rows(&exact_args);
    orders
        .iter()
        .map(|k| {
            let order = k.to_string();
            let mut args = case.to_vec();
            args.extend(["--pade-order", order.as_str()]);
            let pade = hybrid_rows(&args);
            assert_eq!(pade.len(), exact.len());
            exact
                .iter()
                .zip(&pade)
                .filter(|(e, _)| e[0] >= from)
                .map(|(e, p)| (e[c] - p[c]).abs())
                .fold(0.0, f64::max)
        })
        .collect()
}

/// At the default start (θ0 = θ0′ = 0) the Padé hybrid's state is the
/// exact delay's history, all at rest, and θc of the two agrees to
/// 3.4·10⁻⁶ at order 6 (τd = 0.05); the worst is at τ = τd, where the
/// exact solution's derivatives jump (the computed piece's acceleration
/// jumped at τ = 0) and the Padé approximant rings. The error falls with
/// the order like `(τd/K)²` (a jump the approximant smooths over `τd/K`):
/// ≥ 9× from order 2 to 10 (25 predicted), and with `τd`.
#[test]
fn the_pade_and_the_exact_delay_differ_by_the_approximation_error() {
    let orders = [2, 6, 10];
    let short = differences(&["--l-c", "0.9", "--delay", "0.05"], 1, 0.0, &orders);
    assert!(short[0] > short[1] && short[1] > short[2], "{short:?}");
    assert!(short[1] < 1e-5, "order 6, tau_d = 0.05: {short:?}");
    assert!(short[0] / short[2] > 9.0, "{short:?}");
    // A longer delay: a larger approximation error, still far below the
    // 9·10⁻² of the rigid start.
    let long = differences(&["--l-c", "0.9", "--delay", "0.2"], 1, 0.0, &orders);
    assert!(long[0] > long[1] && long[1] > long[2], "{long:?}");
    assert!(
        long[1] < 2e-4 && long[1] > short[1],
        "{long:?} vs {short:?}"
    );
    // Ten delay intervals on, the start's ringing has died out (2.7·10⁻¹⁰).
    let later = differences(&["--l-c", "0.9", "--delay", "0.05"], 1, 0.5, &[6]);
    assert!(later[0] < 1e-8, "tau >= 0.5: {later:?}");
}

/// From a start away from rest, `θ0 = 0.5`, `θ0′ = −0.3`: the history is
/// the rig at rest at θ0, the computed piece starting with θ0′ (so
/// `θp′(0) = 0`: the physical piece has not yet seen that velocity), the
/// same for both models; their θc and θp agree to the approximation error
/// (the velocity's jump at τ = 0 is a rougher input, so it falls more
/// slowly with the order). The rigid start put them 0.25 apart.
#[test]
fn the_two_delay_models_share_a_start_away_from_rest() {
    let case = [
        "--l-c", "0.9", "--delay", "0.05", "--theta0", "0.5", "--omega0", "-0.3",
    ];
    let exact = {
        let mut args = case.to_vec();
        args.extend(["--delay-model", "exact"]);
        hybrid_rows(&args)
    };
    let pade = hybrid_rows(&case);
    assert_eq!(&exact[0][1..5], &[0.5, -0.3, 0.5, 0.0]);
    assert_eq!(&pade[0][1..5], &[0.5, -0.3, 0.5, 0.0]);
    for c in [1, 3] {
        let d = differences(&case, c, 0.0, &[2, 10]);
        assert!(d[1] < d[0] && d[1] < 2e-4, "column {c}: {d:?}");
    }
}

/// The Duffing model: the computed piece feels the specimen only through
/// `k3 xp³` (no inertia of the physical piece, β = 0), so its position
/// agrees to the solvers' error and the physical piece's to the
/// approximation error, 1.4·10⁻⁷ at order 6 (τd = 0.02). The rigid start
/// put the computed pieces 1.1·10⁻² apart.
#[test]
fn the_duffing_delay_models_share_their_start() {
    let case = ["--model", "duffing", "--delay", "0.02"];
    let computed = differences(&case, 1, 0.0, &[6]);
    assert!(computed[0] < 1e-9, "{computed:?}");
    let physical = differences(&case, 3, 0.0, &[2, 6]);
    assert!(
        physical[1] < physical[0] && physical[1] < 1e-6,
        "{physical:?}"
    );
}

/// Without a delay the default start stays rigid: both pieces at (θ0, θ0′).
#[test]
fn without_a_delay_the_hybrid_starts_rigid() {
    let rows = hybrid_rows(&["--theta0", "0.5", "--omega0", "-0.3"]);
    assert_eq!(&rows[0][1..6], &[0.5, -0.3, 0.5, -0.3, 0.0]);
}
