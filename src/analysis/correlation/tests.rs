//! Tests of the correlation sum and exponent: exact sets to Hénon.

use super::grid::distance_key;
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
    assert!(correlation_exponent(&[[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]], &bad_periodic).is_err());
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

/// A correlation sum with `ln C = g(ln r)` (capped at 1) on radii 1e-4..1,
/// 12 per decade, counts rounded as a real sum's would be.
fn synthetic_sum(g: impl Fn(f64) -> f64) -> CorrelationSum {
    let n_points = 100_000usize;
    let n2 = (n_points as f64).powi(2);
    let radii: Vec<f64> = (0..=48)
        .map(|k| 10f64.powf(-4.0 + k as f64 / 12.0))
        .collect();
    let pair_counts: Vec<u64> = radii
        .iter()
        .map(|&r| (g(r.ln()).exp().min(1.0) * n2 / 2.0).round() as u64)
        .collect();
    let correlation = pair_counts.iter().map(|&p| 2.0 * p as f64 / n2).collect();
    CorrelationSum {
        n_points,
        dim: 2,
        metric: Metric::Euclidean,
        periodic: Vec::new(),
        diameter: 1.0,
        r_max_from_pair_budget: false,
        radii,
        pair_counts,
        correlation,
        distance_evaluations: 0,
    }
}

#[test]
fn window_range_of_an_exact_power_law_is_a_point() {
    let sum = synthetic_sum(|x| 1.5 * x - 1.0);
    let cfg = AutoScaling::default();
    let (lo, hi) = correlation_exponent_window_range(&sum, &cfg).unwrap();
    assert!(
        (lo - 1.5).abs() < 1e-3 && (hi - 1.5).abs() < 1e-3,
        "{lo} {hi}"
    );
    let ExponentEstimate::Fitted(f) = fit_scaling_region(&sum, &ScalingRegion::Auto(cfg), 0.05)
    else {
        panic!("no fit")
    };
    assert!(!f.narrow_window && f.windows > 1);
    assert!(f.window_exponent_min <= f.exponent && f.exponent <= f.window_exponent_max);
}

#[test]
fn window_range_follows_a_slowly_bending_slope() {
    // ln C = 1.5 x + κ x²/2 (x = ln r): the local slope 1.5 + κ x changes by
    // κ ln 10 = 0.07 per decade, so decade-wide windows are consistent, and the
    // least-squares slope of a window is the local slope at its centre: the
    // range runs between the centres' slopes.
    let kappa = 0.03;
    let sum = synthetic_sum(|x| 1.5 * x + 0.5 * kappa * x * x - 1.0);
    let cfg = AutoScaling::default();
    let ExponentEstimate::Fitted(f) =
        fit_scaling_region(&sum, &ScalingRegion::Auto(cfg.clone()), 0.05)
    else {
        panic!("no fit")
    };
    let (lo, hi) = correlation_exponent_window_range(&sum, &cfg).unwrap();
    assert_eq!((lo, hi), (f.window_exponent_min, f.window_exponent_max));
    assert!(!f.narrow_window);
    let centre = 0.5 * (f.r_min.ln() + f.r_max.ln());
    assert!((f.exponent - (1.5 + kappa * centre)).abs() < 2e-3, "{f:?}");
    // The window range is wider than the chosen window's own fit: different
    // windows centre at different radii.
    assert!(
        hi - lo > 0.02 && lo < f.exponent && f.exponent < hi,
        "{lo} {hi} {f:?}"
    );
    assert!(
        lo > 1.5 + kappa * (1e-4f64).ln() - 1e-3 && hi < 1.5 + 1e-3,
        "{lo} {hi}"
    );
}

#[test]
fn a_narrow_scaling_region_is_fitted_and_flagged() {
    // Regression: with the local slope 2 + 0.15 x bending by
    // 0.35 per decade, no window of slopes within 0.1 of their mean spans a
    // decade; ν used to be missing. Now the widest window is fitted and flagged.
    let kappa = 0.15;
    let sum = synthetic_sum(|x| 2.0 * x + 0.5 * kappa * x * x - 1.0);
    match fit_scaling_region(&sum, &ScalingRegion::Auto(AutoScaling::default()), 0.05) {
        ExponentEstimate::Fitted(f) => {
            assert!(f.narrow_window, "{f:?}");
            assert!(f.r_max / f.r_min < 10.0, "{f:?}");
            let centre = 0.5 * (f.r_min.ln() + f.r_max.ln());
            assert!((f.exponent - (2.0 + kappa * centre)).abs() < 5e-3, "{f:?}");
            assert!(f.window_exponent_min <= f.exponent && f.exponent <= f.window_exponent_max);
        }
        other => panic!("{other:?}"),
    }
}
