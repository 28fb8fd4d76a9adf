//! Probe one cell with a given transient (development aid).
use hybridsim::models::Parameters;
use hybridsim::study::basin::{attractor_of, BasinSettings};
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let (mu, th, om, tr) = (a[0], a[1], a[2], a[3] as usize);
    let p = Parameters {
        mu_bar: mu,
        ..Parameters::default()
    };
    let s = BasinSettings {
        transient_periods: tr,
        ..BasinSettings::default()
    };
    let r = p.reference().unwrap();
    let h = p.hybrid().unwrap();
    let x = attractor_of(&r, &[th, om], &s).unwrap();
    let y = attractor_of(&h, &h.initial_state(th, om), &s).unwrap();
    println!("ref {} {:?}\nhyb {} {:?}", x.label(), x, y.label(), y);
}
