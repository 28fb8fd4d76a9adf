//! The paper's parameter set, its defaults and its validation.

use super::{Actuator, Controller, Forcing, HybridPendulum, Interface, ReferencePendulum};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// All parameters of the reference/hybrid pair, named after the paper's symbols
/// (Section 3.3, Eq. 22). `Default` is the paper's baseline (Section 4) with
/// `μ̄ = 1.2`, the paper's first chaotic showcase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Parameters {
    /// Forcing amplitude `μ̄` (Eq. 26).
    pub mu_bar: f64,
    /// Forcing frequency `Ω` (Eq. 26), > 0.
    pub omega: f64,
    /// Damping `γ` (Eq. 22d), ≥ 0.
    pub gamma: f64,
    /// Computational piece's length fraction `Lc ∈ (0, 1)` (Eq. 22b); `Lp = 1 − Lc`.
    pub l_c: f64,
    /// Actuator mass `Ma` (Eq. 22f), ≥ 0.
    pub m_a: f64,
    /// Actuator damping `γa` (Eq. 22f), ≥ 0.
    pub gamma_a: f64,
    /// Actuator stiffness `Ka` (Eq. 22f), ≥ 0.
    pub k_a: f64,
    /// Proportional gain `Kp` (Eq. 22g), ≥ 0.
    pub k_p: f64,
    /// Integral gain `Ki` (Eq. 22g), ≥ 0.
    pub k_i: f64,
    /// Derivative gain `Kd`, ≥ 0 (not in the paper, whose controller is PI,
    /// `Kd = 0`): `C(s) = (Kd s² + Kp s + Ki)/s`. Omitted from serialized
    /// output when 0, so PI runs write what they always did.
    #[serde(skip_serializing_if = "is_zero")]
    pub k_d: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            mu_bar: 1.2,
            omega: 1.0,
            gamma: 0.1,
            l_c: 0.6,
            m_a: 0.5,
            gamma_a: 25.0,
            k_a: 12.5,
            k_p: 10.0,
            k_i: 3.0,
            k_d: 0.0,
        }
    }
}

/// A parameter's name, value, range predicate and range in words.
type RangeCheck = (&'static str, f64, fn(f64) -> bool, &'static str);

/// Names of the parameters, as accepted in config files (and, with `-` for `_`, as flags).
pub const PARAMETER_NAMES: [&str; 10] = [
    "mu_bar", "omega", "gamma", "l_c", "m_a", "gamma_a", "k_a", "k_p", "k_i", "k_d",
];

impl Parameters {
    /// Check every parameter's range and that the interface loop is stable.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending parameter and its
    /// valid range; [`Error::UnstableInterface`] when `Dp(s)` is not Hurwitz.
    pub fn validate(&self) -> Result<()> {
        self.validate_ranges()?;
        self.interface().map(|_| ())
    }

    /// Check every parameter's range only (not the interface loop).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending parameter and its valid range.
    pub fn validate_ranges(&self) -> Result<()> {
        let checks: [RangeCheck; 10] = [
            (
                "mu_bar",
                self.mu_bar,
                |v| v.abs() <= 1e6,
                "a finite number with |mu_bar| <= 1e6",
            ),
            (
                "omega",
                self.omega,
                |v| v > 0.0 && v <= 1e6,
                "a number in (0, 1e6]",
            ),
            (
                "gamma",
                self.gamma,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
            (
                "l_c",
                self.l_c,
                |v| v > 0.0 && v < 1.0,
                "a number in (0, 1) (Lc + Lp = 1)",
            ),
            (
                "m_a",
                self.m_a,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
            (
                "gamma_a",
                self.gamma_a,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
            (
                "k_a",
                self.k_a,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
            (
                "k_p",
                self.k_p,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
            (
                "k_i",
                self.k_i,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
            (
                "k_d",
                self.k_d,
                |v| (0.0..=1e6).contains(&v),
                "a number in [0, 1e6]",
            ),
        ];
        for (name, value, ok, expected) in checks {
            if !value.is_finite() || !ok(value) {
                return Err(Error::invalid(name, value, expected));
            }
        }
        Ok(())
    }

    /// The forcing `μ̄ cos(Ωτ)`.
    pub fn forcing(&self) -> Forcing {
        Forcing {
            mu_bar: self.mu_bar,
            omega: self.omega,
        }
    }

    /// The paper's interface (PI controller + spring–mass–damper actuator),
    /// or PID with the same actuator when `Kd > 0`.
    ///
    /// # Errors
    /// As [`Interface::paper`] / [`Interface::new`].
    pub fn interface(&self) -> Result<Interface> {
        if self.k_d == 0.0 {
            return Interface::paper(self.m_a, self.gamma_a, self.k_a, self.k_p, self.k_i);
        }
        Interface::new(
            Controller::Pid {
                k_p: self.k_p,
                k_i: self.k_i,
                k_d: self.k_d,
            },
            Actuator::SpringMassDamper {
                m_a: self.m_a,
                gamma_a: self.gamma_a,
                k_a: self.k_a,
            },
        )
    }

    /// The reference pendulum (Eq. 23); it does not involve the interface.
    ///
    /// # Errors
    /// As [`Parameters::validate_ranges`].
    pub fn reference(&self) -> Result<ReferencePendulum> {
        self.validate_ranges()?;
        Ok(ReferencePendulum {
            gamma: self.gamma,
            forcing: self.forcing(),
        })
    }

    /// The hybrid pendulum (Eqs. 24–25).
    ///
    /// # Errors
    /// As [`Parameters::validate`].
    pub fn hybrid(&self) -> Result<HybridPendulum> {
        self.validate()?;
        HybridPendulum::new(self.l_c, self.gamma, self.forcing(), self.interface()?)
    }

    /// Set a parameter by its config name.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an unknown name (with the nearest valid one).
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let slot = match name {
            "mu_bar" => &mut self.mu_bar,
            "omega" => &mut self.omega,
            "gamma" => &mut self.gamma,
            "l_c" => &mut self.l_c,
            "m_a" => &mut self.m_a,
            "gamma_a" => &mut self.gamma_a,
            "k_a" => &mut self.k_a,
            "k_p" => &mut self.k_p,
            "k_i" => &mut self.k_i,
            "k_d" => &mut self.k_d,
            _ => {
                return Err(Error::invalid(
                    "parameter",
                    name,
                    format!(
                        "one of {} (did you mean `{}`?)",
                        PARAMETER_NAMES.join(", "),
                        nearest_name(name, &PARAMETER_NAMES)
                    ),
                ));
            }
        };
        *slot = value;
        Ok(())
    }
}

/// Parse a TOML config of parameter values over the defaults; unknown keys are
/// rejected with the nearest valid name. Values are not range-checked here
/// (call [`Parameters::validate`]), so a config may be completed by flags.
///
/// # Errors
/// [`Error::Config`] for malformed TOML, unknown keys or non-numeric values.
pub fn parse_config(text: &str) -> Result<Parameters> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| Error::Config {
        // toml's message can span lines; errors are one line.
        reason: format!(
            "malformed TOML: {}",
            e.message()
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty())
                .collect::<Vec<_>>()
                .join("; ")
        ),
    })?;
    let mut p = Parameters::default();
    for (key, value) in &table {
        if !PARAMETER_NAMES.contains(&key.as_str()) {
            return Err(Error::Config {
                reason: format!(
                    // Escaped: a quoted TOML key may hold a newline (found by fuzzing).
                    "unknown config key `{}` (did you mean `{}`? valid keys: {})",
                    key.escape_debug(),
                    nearest_name(key, &PARAMETER_NAMES),
                    PARAMETER_NAMES.join(", ")
                ),
            });
        }
        let v = match value {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return Err(Error::Config {
                    reason: format!(
                        "config key `{key}` must be a number, got {}",
                        other.type_str()
                    ),
                })
            }
        };
        p.set(key, v)?;
    }
    Ok(p)
}

/// The candidate closest to `name` in Levenshtein distance.
pub fn nearest_name<'a>(name: &str, candidates: &[&'a str]) -> &'a str {
    candidates
        .iter()
        .copied()
        .min_by_key(|c| levenshtein(name, c))
        .unwrap_or("")
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_suggests_the_nearest_key() {
        let e = parse_config("mu_bar = 0.7\nkp = 3\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`kp`") && e.contains("did you mean `k_p`"),
            "{e}"
        );
        assert_eq!(parse_config("k_i = 10").unwrap().k_i, 10.0);
        assert!(parse_config("k_i = \"ten\"").is_err());
        assert!(parse_config("k_i = ").is_err());
    }

    #[test]
    fn malformed_toml_gets_a_one_line_error() {
        let e = parse_config("mu_bar = \n").unwrap_err().to_string();
        assert!(
            e.starts_with("malformed TOML") && !e.contains('\n'),
            "{e:?}"
        );
        // Fuzzer find: a quoted key holding an escaped newline.
        let e = parse_config("\"a\\nb\" = 0").unwrap_err().to_string();
        assert!(e.contains("`a\\nb`") && !e.contains('\n'), "{e:?}");
    }

    #[test]
    fn defaults_are_the_paper_baseline_and_valid() {
        let p = Parameters::default();
        assert_eq!(
            (p.l_c, p.m_a, p.gamma, p.gamma_a, p.k_a, p.k_i, p.k_p, p.omega),
            (0.6, 0.5, 0.1, 25.0, 12.5, 3.0, 10.0, 1.0)
        );
        p.validate().unwrap();
        assert_eq!(p.hybrid().unwrap().jacobian_trace().round(), -2366.0);
    }

    #[test]
    fn each_bad_value_names_its_parameter() {
        for (name, v) in [
            ("l_c", 1.3),
            ("l_c", 0.0),
            ("omega", 0.0),
            ("gamma", -1.0),
            ("k_i", f64::NAN),
            ("mu_bar", f64::INFINITY),
        ] {
            let mut p = Parameters::default();
            p.set(name, v).unwrap();
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        }
    }

    #[test]
    fn unknown_names_suggest_the_nearest() {
        let e = Parameters::default()
            .set("k_ii", 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `k_i`"), "{e}");
    }

    #[test]
    fn config_rejects_unknown_keys() {
        let e = toml::from_str::<Parameters>("mu_bar = 0.7\nkp = 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("kp"), "{e}");
        let p: Parameters = toml::from_str("mu_bar = 0.7\n").unwrap();
        assert_eq!(p.mu_bar, 0.7);
        assert_eq!(p.k_i, 3.0);
    }
}
