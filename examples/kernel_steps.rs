//! Rodas5P on the hybrid pendulum with the sized kernels and with the
//! runtime-sized ones, side by side in one run:
//!
//! ```text
//! cargo run --release --example kernel_steps -- [traj|lyap] [sized|runtime|both] [reps]
//! ```
//!
//! - `traj`: μ̄ = 1.2 from rest to τ = 1000 at tol 1e-7 (`integrate_to`), no tangent;
//! - `lyap`: the full 5-exponent Lyapunov spectrum (`lyapunov_spectrum`,
//!   discrete QR every Δτ = 1, tangent error control on), transient 50, τ = 250.
//!
//! With `both`, the two paths run alternately `reps` times each (default 5);
//! the best wall time of each, their ratio, the steps and whether the final
//! states (and the QR log sums) agree bit for bit are printed. With `sized`
//! or `runtime` only that path runs once (for `valgrind --tool=callgrind`:
//! instructions per step = total / steps printed).

use hybridsim::analysis::{lyapunov_spectrum, LyapunovSettings};
use hybridsim::integrate::rosenbrock::Rodas5P;
use hybridsim::integrate::{integrate_to, set_sized_kernels, Stepper, StepperOptions, Tolerances};
use hybridsim::models::Parameters;
use hybridsim::System;
use std::time::Instant;

/// One run: steps (accepted + rejected) and the bits of the final state and
/// tangent (of the exponents and their standard errors for `lyap`).
fn run(lyap: bool) -> (u64, Vec<u64>) {
    let p = Parameters {
        mu_bar: 1.2,
        ..Parameters::default()
    };
    let sys = p.hybrid().expect("hybrid");
    let options = StepperOptions {
        tolerances: Tolerances {
            rtol: 1e-7,
            atol: 1e-7,
        },
        ..StepperOptions::default()
    };
    let n = sys.dim();
    let mut bits = Vec::new();
    if !lyap {
        let mut st = Rodas5P::new(&sys, 0.0, &vec![0.0; n], &[], options).expect("stepper");
        integrate_to(&mut st, 1000.0).expect("integration");
        bits.extend(st.state().iter().map(|x| x.to_bits()));
        let s = st.stats();
        return (s.accepted + s.rejected, bits);
    }
    let settings = LyapunovSettings {
        transient: 50.0,
        t_end: 250.0,
        ..LyapunovSettings::default()
    };
    let spectrum = lyapunov_spectrum(&sys, 0.0, &vec![0.0; n], &settings).expect("spectrum");
    bits.extend(
        spectrum
            .exponents
            .iter()
            .chain(&spectrum.exponents_stderr)
            .map(|x| x.to_bits()),
    );
    let s = spectrum.stats;
    (s.accepted + s.rejected, bits)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let lyap = args.first().map(String::as_str) == Some("lyap");
    let mode = args.get(1).map(String::as_str).unwrap_or("both");
    let reps: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let timed = |sized: bool| {
        set_sized_kernels(sized);
        let start = Instant::now();
        let out = run(lyap);
        (out, start.elapsed().as_secs_f64())
    };
    match mode {
        "sized" | "runtime" => {
            let ((steps, _), secs) = timed(mode == "sized");
            println!("{mode}: {steps} steps, {secs:.4} s");
        }
        _ => {
            let (mut best_s, mut best_r) = (f64::INFINITY, f64::INFINITY);
            let (mut out_s, mut out_r) = (None, None);
            for _ in 0..reps {
                let (o, t) = timed(true);
                best_s = best_s.min(t);
                out_s = Some(o);
                let (o, t) = timed(false);
                best_r = best_r.min(t);
                out_r = Some(o);
            }
            let ((steps_s, bits_s), (steps_r, bits_r)) = (out_s.unwrap(), out_r.unwrap());
            println!(
                "{}: sized {best_s:.4} s ({:.3} µs/step), runtime {best_r:.4} s ({:.3} µs/step), ratio runtime/sized {:.3}; steps {steps_s} / {steps_r}; bits equal: {}",
                if lyap { "lyap" } else { "traj" },
                1e6 * best_s / steps_s as f64,
                1e6 * best_r / steps_r as f64,
                best_r / best_s,
                bits_s == bits_r
            );
        }
    }
}
