use hybridsim::integrate::{integrate_to, make_stepper, sample_at, uniform_times, Solver, StepperOptions, Tolerances};
use hybridsim::models::Parameters;
use hybridsim::System;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mu: f64 = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1.2);
    let t_end: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(20.0);
    let mut p = Parameters::default();
    p.mu_bar = mu;
    let sys = p.hybrid().unwrap();
    let n = sys.dim();
    let y0 = vec![0.0; n];
    let times = uniform_times(0.0, t_end, 0.5).unwrap();
    let opts = |tol: f64| StepperOptions { tolerances: Tolerances { rtol: tol, atol: tol }, ..StepperOptions::default() };
    let mut r = make_stepper(Solver::Stiff, &sys, 0.0, &y0, &[], opts(1e-13)).unwrap();
    let reference = sample_at(r.as_mut(), &times).unwrap();
    for tol in [1e-7, 1e-9, 1e-11] {
        for solver in [Solver::Exp, Solver::Stiff] {
            // dense
            let mut st = make_stepper(solver, &sys, 0.0, &y0, &[], opts(tol)).unwrap();
            let tr = sample_at(st.as_mut(), &times).unwrap();
            let mut dense = vec![0.0f64; n];
            for s in 0..tr.len() { for c in 0..n { dense[c] = dense[c].max((tr.sample(s)[c]-reference.sample(s)[c]).abs()/tol); } }
            // landing
            let mut st = make_stepper(solver, &sys, 0.0, &y0, &[], opts(tol)).unwrap();
            let mut land = vec![0.0f64; n];
            for (s, &t) in times.iter().enumerate().skip(1) { integrate_to(st.as_mut(), t).unwrap(); for c in 0..n { land[c] = land[c].max((st.state()[c]-reference.sample(s)[c]).abs()/tol); } }
            println!("{solver:?} tol {tol:e}: dense/tol {:?}\n      landing/tol {:?}", dense.iter().map(|x| format!("{x:.1e}")).collect::<Vec<_>>(), land.iter().map(|x| format!("{x:.1e}")).collect::<Vec<_>>());
        }
    }
}
