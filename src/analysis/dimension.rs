//! Lyapunov (Kaplan–Yorke) dimension of an attractor from its Lyapunov spectrum.
//!
//! Paper Eq. (28); Kaplan & Yorke (1979), *Chaotic behavior of multidimensional
//! difference equations*, Lecture Notes in Mathematics 730.

use serde::Serialize;

use crate::error::{Error, Result};

/// Which branch of the Kaplan–Yorke formula applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KaplanYorkeCase {
    /// `λ1 < 0`: no non-negative partial sum, `d_L = 0` (a stable fixed point).
    AllNegative,
    /// `0 ≤ j < n`: the interpolating formula `j + S_j/|λ_{j+1}|`.
    Interpolated,
    /// Every partial sum is non-negative (no volume contraction): `d_L = n`.
    AllPartialSumsNonNegative,
}

/// Kaplan–Yorke dimension with the data and branch it came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LyapunovDimension {
    /// `d_L`.
    pub value: f64,
    /// First-order standard error of `d_L` from independent per-exponent
    /// errors; `None` when no errors were given.
    pub stderr: Option<f64>,
    /// `j`: the largest index with `λ1 + … + λj ≥ 0` (0 if there is none).
    pub j: usize,
    /// Which branch of the formula applied.
    pub case: KaplanYorkeCase,
    /// The exponents used, sorted descending.
    pub exponents: Vec<f64>,
    /// Their standard errors, in the same order, if given.
    pub exponent_stderrs: Option<Vec<f64>>,
}

/// Kaplan–Yorke (Lyapunov) dimension, paper Eq. (28):
///
/// `d_L = j + (λ1 + … + λj) / |λ_{j+1}|`,
///
/// with the exponents sorted descending and `j` the largest index whose
/// partial sum `S_j = λ1 + … + λj` is non-negative. Edge cases: if `λ1 < 0`
/// then `j = 0` and `d_L = 0`; if every partial sum is non-negative then
/// `d_L = n` (the formula has no `λ_{j+1}`). Because the exponents are
/// sorted, `S_j ≥ 0 > S_{j+1}` forces `λ_{j+1} < 0`, so the division is safe.
///
/// Pass the exponents of the phase space you mean: the paper's extended phase
/// space includes time, whose exact zero exponent adds one to `d_L`.
///
/// The input need not be sorted; it is sorted here.
///
/// # Errors
/// [`Error::Analysis`] if `exponents` is empty or holds a non-finite value.
pub fn lyapunov_dimension(exponents: &[f64]) -> Result<LyapunovDimension> {
    kaplan_yorke(exponents, None)
}

/// [`lyapunov_dimension`] with a standard error propagated to first order
/// from independent per-exponent standard errors `σ_i`:
///
/// `σ_d² = Σ_{i≤j} σ_i² / λ_{j+1}² + S_j² σ_{j+1}² / λ_{j+1}⁴`
///
/// (the partial derivatives of `j − S_j/λ_{j+1}`). On the two edge branches
/// `d_L` is locally constant and the error is 0; near a branch change (e.g.
/// `λ1 ≈ 0`) a first-order error understates the real uncertainty.
///
/// # Errors
/// [`Error::Analysis`] if the slices differ in length, are empty, or hold a
/// non-finite value or a negative standard error.
pub fn lyapunov_dimension_with_errors(
    exponents: &[f64],
    stderrs: &[f64],
) -> Result<LyapunovDimension> {
    if stderrs.len() != exponents.len() {
        return Err(fail(format!(
            "{} exponents but {} standard errors",
            exponents.len(),
            stderrs.len()
        )));
    }
    if let Some(s) = stderrs.iter().find(|s| !(s.is_finite() && **s >= 0.0)) {
        return Err(fail(format!(
            "standard errors must be finite and >= 0, got {s}"
        )));
    }
    kaplan_yorke(exponents, Some(stderrs))
}

fn fail(reason: String) -> Error {
    Error::Analysis {
        analysis: "Lyapunov dimension",
        reason,
    }
}

fn kaplan_yorke(exponents: &[f64], stderrs: Option<&[f64]>) -> Result<LyapunovDimension> {
    if exponents.is_empty() {
        return Err(fail("no exponents given".into()));
    }
    if let Some(x) = exponents.iter().find(|x| !x.is_finite()) {
        return Err(fail(format!("non-finite exponent {x}")));
    }
    let mut order: Vec<usize> = (0..exponents.len()).collect();
    order.sort_by(|&a, &b| exponents[b].total_cmp(&exponents[a]));
    let lambda: Vec<f64> = order.iter().map(|&i| exponents[i]).collect();
    let sigma: Option<Vec<f64>> = stderrs.map(|s| order.iter().map(|&i| s[i]).collect());

    let n = lambda.len();
    // Partial sums are concave in j (sorted descending), so the first
    // negative one ends the search.
    let mut j = 0;
    let mut sum = 0.0;
    while j < n && sum + lambda[j] >= 0.0 {
        sum += lambda[j];
        j += 1;
    }
    let (value, case, err) = if j == 0 {
        (0.0, KaplanYorkeCase::AllNegative, 0.0)
    } else if j == n {
        (n as f64, KaplanYorkeCase::AllPartialSumsNonNegative, 0.0)
    } else {
        let next = lambda[j];
        let value = j as f64 + sum / next.abs();
        let err = sigma.as_ref().map_or(0.0, |s| {
            let from_sum: f64 = s[..j].iter().map(|x| x * x).sum::<f64>() / (next * next);
            let from_next = (sum * s[j]).powi(2) / next.powi(4);
            (from_sum + from_next).sqrt()
        });
        (value, KaplanYorkeCase::Interpolated, err)
    };
    Ok(LyapunovDimension {
        value,
        stderr: sigma.as_ref().map(|_| err),
        j,
        case,
        exponents: lambda,
        exponent_stderrs: sigma,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lorenz_values() {
        let d = lyapunov_dimension(&[0.9056, 0.0, -14.5723]).unwrap();
        assert_eq!(d.j, 2);
        assert_eq!(d.case, KaplanYorkeCase::Interpolated);
        assert!((d.value - 2.0621).abs() < 1e-4, "{}", d.value);
        assert!((d.value - (2.0 + 0.9056 / 14.5723)).abs() < 1e-15);
    }

    #[test]
    fn unsorted_input_is_sorted() {
        let d = lyapunov_dimension(&[-14.5723, 0.9056, 0.0]).unwrap();
        assert_eq!(d.exponents, vec![0.9056, 0.0, -14.5723]);
        assert!((d.value - 2.0621).abs() < 1e-4);
    }

    #[test]
    fn hand_computed_interpolation() {
        // S_1 = 1, S_2 = 0.5 ≥ 0, S_3 = -1.5 < 0 → j = 2, d = 2 + 0.5/2.
        let d = lyapunov_dimension(&[1.0, -0.5, -2.0, -3.0]).unwrap();
        assert_eq!(d.j, 2);
        assert!((d.value - 2.25).abs() < 1e-15);
        // S_1 = 0.3, S_2 = -0.7 → j = 1, d = 1 + 0.3/1.
        let d = lyapunov_dimension(&[0.3, -1.0]).unwrap();
        assert_eq!(d.j, 1);
        assert!((d.value - 1.3).abs() < 1e-15);
        // A zero partial sum counts as non-negative: S_2 = 0 → d = 2 + 0/|λ3|.
        let d = lyapunov_dimension(&[1.0, -1.0, -1.0]).unwrap();
        assert_eq!(d.j, 2);
        assert_eq!(d.value, 2.0);
    }

    #[test]
    fn edge_cases() {
        let d = lyapunov_dimension(&[-0.15, -0.15]).unwrap();
        assert_eq!(
            (d.value, d.j, d.case),
            (0.0, 0, KaplanYorkeCase::AllNegative)
        );
        let d = lyapunov_dimension(&[0.5, 0.0, -0.2]).unwrap();
        assert_eq!(
            (d.value, d.j, d.case),
            (3.0, 3, KaplanYorkeCase::AllPartialSumsNonNegative)
        );
        // The reference pendulum's periodic orbit in extended phase space: (0, −0.15, −0.15).
        let d = lyapunov_dimension(&[0.0, -0.15, -0.15]).unwrap();
        assert_eq!((d.value, d.j), (1.0, 1));
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(lyapunov_dimension(&[]).is_err());
        assert!(lyapunov_dimension(&[0.1, f64::NAN]).is_err());
        assert!(lyapunov_dimension_with_errors(&[0.1, -1.0], &[0.1]).is_err());
        assert!(lyapunov_dimension_with_errors(&[0.1, -1.0], &[0.1, -0.1]).is_err());
    }

    #[test]
    fn error_propagation_matches_finite_differences() {
        let lambda = [0.9056, 0.0, -14.5723];
        let sigma = [0.01, 0.002, 0.05];
        let d = lyapunov_dimension_with_errors(&lambda, &sigma).unwrap();
        // Hand formula: σ² = (σ1² + σ2²)/λ3² + S² σ3²/λ3⁴.
        let s: f64 = 0.9056;
        let l3: f64 = 14.5723;
        let expected = ((0.01f64.powi(2) + 0.002f64.powi(2)) / l3.powi(2)
            + s.powi(2) * 0.05f64.powi(2) / l3.powi(4))
        .sqrt();
        assert!((d.stderr.unwrap() - expected).abs() < 1e-15);
        // Against central differences of d_L.
        let h = 1e-6;
        let mut var = 0.0;
        for i in 0..3 {
            let mut up = lambda;
            let mut down = lambda;
            up[i] += h;
            down[i] -= h;
            let g = (lyapunov_dimension(&up).unwrap().value
                - lyapunov_dimension(&down).unwrap().value)
                / (2.0 * h);
            var += (g * sigma[i]).powi(2);
        }
        assert!((d.stderr.unwrap() - var.sqrt()).abs() < 1e-9);
        // Errors follow their exponents through the sort.
        let d2 =
            lyapunov_dimension_with_errors(&[-14.5723, 0.0, 0.9056], &[0.05, 0.002, 0.01]).unwrap();
        assert_eq!(d2.stderr, d.stderr);
    }
}
