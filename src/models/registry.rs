//! The parameter registry: every model parameter declared once.
//!
//! A [`ParameterSpec`] holds a parameter's name (the config key, and with `-`
//! for `_` the command-line flag), its symbol in the paper, its meaning, unit,
//! default, valid range and whether the reference system depends on it. A
//! model's parameter struct is generated from a list of specs by
//! [`parameter_struct!`](crate::parameter_struct), which also writes its
//! `Default`, its by-name access ([`ParameterSet`]) and its registry. The
//! command-line flags, config keys, "did you mean" suggestions, validation
//! messages, table/CSV headers and the sweepable parameter lists all read the
//! registry, so a parameter added to it appears everywhere at once.

use crate::error::{Error, Result};

/// One end of a valid range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// The end value is allowed.
    Closed(f64),
    /// The end value is excluded.
    Open(f64),
}

/// The valid values of a parameter (always finite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// `|v| ≤ limit`.
    Symmetric(f64),
    /// Between two bounds.
    Interval(Bound, Bound),
    /// Above a bound, `+∞` included (a filter bandwidth whose limit `∞` is "no filter").
    AboveOrInfinite(Bound),
}

impl Range {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Range {
        Range::Interval(Bound::Closed(lo), Bound::Closed(hi))
    }

    /// `(lo, hi]`.
    pub const fn left_open(lo: f64, hi: f64) -> Range {
        Range::Interval(Bound::Open(lo), Bound::Closed(hi))
    }

    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64) -> Range {
        Range::Interval(Bound::Open(lo), Bound::Open(hi))
    }

    /// Whether `v` is finite and inside the range.
    pub fn contains(&self, v: f64) -> bool {
        if let Range::AboveOrInfinite(lo) = *self {
            return match lo {
                Bound::Closed(a) => v >= a,
                Bound::Open(a) => v > a,
            };
        }
        if !v.is_finite() {
            return false;
        }
        match *self {
            Range::Symmetric(limit) => v.abs() <= limit,
            Range::Interval(lo, hi) => {
                let above = match lo {
                    Bound::Closed(a) => v >= a,
                    Bound::Open(a) => v > a,
                };
                let below = match hi {
                    Bound::Closed(b) => v <= b,
                    Bound::Open(b) => v < b,
                };
                above && below
            }
            Range::AboveOrInfinite(_) => unreachable!("handled above"),
        }
    }

    /// The range in words, as error messages and `hybridsim params` print it
    /// (`a number in (0, 1e6]`).
    pub fn describe(&self, name: &str) -> String {
        match *self {
            Range::Symmetric(limit) => {
                format!("a finite number with |{name}| <= {}", short(limit))
            }
            Range::Interval(lo, hi) => {
                let (open, a) = match lo {
                    Bound::Closed(a) => ('[', a),
                    Bound::Open(a) => ('(', a),
                };
                let (close, b) = match hi {
                    Bound::Closed(b) => (']', b),
                    Bound::Open(b) => (')', b),
                };
                format!("a number in {open}{}, {}{close}", short(a), short(b))
            }
            Range::AboveOrInfinite(lo) => match lo {
                Bound::Closed(a) => format!("a number >= {} or inf", short(a)),
                Bound::Open(a) => format!("a number > {} or inf", short(a)),
            },
        }
    }
}

/// A number in its shortest readable form: `1e6`, `0.5`, `1e-300` (never hundreds of digits).
pub fn short(v: f64) -> String {
    if v != 0.0 && v.is_finite() && (v.abs() >= 1e5 || v.abs() < 1e-4) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A derived number (a limit computed from other settings) in short form, to
/// ten significant digits: `500 + 20 × 0.1` prints as `502`, not
/// `502.00000000000006`.
pub fn approx(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    short(format!("{v:.9e}").parse().unwrap_or(v))
}

/// A model parameter, declared once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterSpec {
    /// Config key and (with `-` for `_`) command-line flag, e.g. `k_i`.
    pub name: &'static str,
    /// The paper's symbol, e.g. `Ki`.
    pub symbol: &'static str,
    /// What it is, in a few words.
    pub meaning: &'static str,
    /// Unit (`-` for non-dimensional).
    pub unit: &'static str,
    /// Default value.
    pub default: f64,
    /// Valid values.
    pub range: Range,
    /// Extra words appended to the range in error messages (e.g. `(Lc + Lp = 1)`).
    pub range_note: &'static str,
    /// Whether the reference (unsplit) system depends on it.
    pub affects_reference: bool,
    /// Whether serialised output omits it when it equals its default (parameters
    /// beyond the paper, so the paper's runs write what they always did).
    pub omit_at_default: bool,
}

impl ParameterSpec {
    /// The valid range in words, with its note.
    pub fn expected(&self) -> String {
        let mut s = self.range.describe(self.name);
        if !self.range_note.is_empty() {
            s.push(' ');
            s.push_str(self.range_note);
        }
        s
    }

    /// The command-line flag, `--k-i`.
    pub fn flag(&self) -> String {
        format!("--{}", self.name.replace('_', "-"))
    }

    /// Check a value against the range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the parameter and its range.
    pub fn check(&self, value: f64) -> Result<()> {
        if self.range.contains(value) {
            Ok(())
        } else {
            Err(Error::invalid(
                self.name,
                short_value(value),
                self.expected(),
            ))
        }
    }
}

/// A parameter whose value is one of a few named options (a part of the
/// interface: `controller = "pid"`), declared once like a [`ParameterSpec`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChoiceSpec {
    /// Config key and (with `-` for `_`) command-line flag, e.g. `delay_model`.
    pub name: &'static str,
    /// What it chooses, in a few words.
    pub meaning: &'static str,
    /// The options: (name, what it is).
    pub options: &'static [(&'static str, &'static str)],
    /// The default option's name.
    pub default: &'static str,
}

impl ChoiceSpec {
    /// The description `hybridsim params --json` and Python's `params()`
    /// give: name, meaning, options (name and what it is), default, flag.
    pub fn to_json(&self) -> serde_json::Value {
        let options: Vec<serde_json::Value> = self
            .options
            .iter()
            .map(|(name, about)| serde_json::json!({ "name": name, "about": about }))
            .collect();
        serde_json::json!({
            "name": self.name,
            "meaning": self.meaning,
            "options": options,
            "default": self.default,
            "flag": self.flag(),
        })
    }

    /// The option names, in order.
    pub fn names(&self) -> Vec<&'static str> {
        self.options.iter().map(|o| o.0).collect()
    }

    /// The command-line flag, `--delay-model`.
    pub fn flag(&self) -> String {
        format!("--{}", self.name.replace('_', "-"))
    }

    /// The valid options in words, as messages print them.
    pub fn expected(&self) -> String {
        format!("one of {}", self.names().join(", "))
    }

    /// The index of option `value`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the options and the nearest one.
    pub fn index(&self, value: &str) -> Result<usize> {
        let names = self.names();
        names.iter().position(|n| *n == value).ok_or_else(|| {
            Error::invalid(
                self.name,
                value.escape_debug(),
                format!(
                    "{} (did you mean `{}`?)",
                    self.expected(),
                    nearest_name(value, &names)
                ),
            )
        })
    }
}

/// A choice parameter's value: an enum whose variants are the options of its
/// [`ChoiceSpec`], in order (strings only at the edges).
pub trait Choice: Sized + Copy + PartialEq + 'static {
    /// The spec listing the options.
    const SPEC: ChoiceSpec;
    /// Every variant, in the order of `SPEC.options`.
    const ALL: &'static [Self];

    /// The option's name.
    fn name(self) -> &'static str {
        let i = Self::ALL.iter().position(|v| *v == self).unwrap_or(0);
        Self::SPEC.options[i].0
    }

    /// The variant called `value`.
    ///
    /// # Errors
    /// As [`ChoiceSpec::index`].
    fn parse(value: &str) -> Result<Self> {
        Ok(Self::ALL[Self::SPEC.index(value)?])
    }
}

/// Declare a choice enum: its variants, their names and descriptions, the
/// [`ChoiceSpec`] and the [`Choice`], `Default`, serde implementations.
#[macro_export]
macro_rules! choice_enum {
    (
        $(#[$meta:meta])*
        pub enum $name:ident as $spec:ident ($key:literal, $meaning:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $option:literal : $about:literal ),+ $(,)?
        }
        default $default:ident = $default_option:literal
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant, )+
        }

        #[doc = concat!("The choice parameter `", $key, "`: ", $meaning, ".")]
        pub const $spec: $crate::models::registry::ChoiceSpec = $crate::models::registry::ChoiceSpec {
            name: $key,
            meaning: $meaning,
            options: &[$( ($option, $about) ),+],
            default: $default_option,
        };

        impl $crate::models::registry::Choice for $name {
            const SPEC: $crate::models::registry::ChoiceSpec = $spec;
            const ALL: &'static [Self] = &[$( $name::$variant ),+];
        }

        impl Default for $name {
            fn default() -> Self {
                $name::$default
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::models::registry::Choice::name(*self))
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
                serializer.serialize_str($crate::models::registry::Choice::name(*self))
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
                let text = <String as serde::Deserialize>::deserialize(deserializer)?;
                <$name as $crate::models::registry::Choice>::parse(&text)
                    .map_err(serde::de::Error::custom)
            }
        }
    };
}

/// A user's value as it is echoed in messages: short, and `NaN`/`inf` as typed.
fn short_value(v: f64) -> String {
    if v.is_finite() {
        short(v)
    } else {
        format!("{v}")
    }
}

/// A model's parameters, accessed by registry name.
pub trait ParameterSet: Sized + Copy + Default {
    /// The registry of this parameter set, in declaration order.
    fn specs() -> &'static [ParameterSpec];

    /// The value of parameter `name`, if it belongs to this set.
    fn get(&self, name: &str) -> Option<f64>;

    /// A mutable reference to parameter `name`, if it belongs to this set.
    fn slot(&mut self, name: &str) -> Option<&mut f64>;

    /// The choice parameters (parts named by a word, e.g. `controller`), in order.
    fn choice_specs() -> &'static [ChoiceSpec] {
        &[]
    }

    /// The value of choice parameter `name` as its name (`pi`), if it belongs to this set.
    fn get_choice(&self, _name: &str) -> Option<&'static str> {
        None
    }

    /// Set choice parameter `name` to the option called `value`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an unknown option (with the nearest one)
    /// or a name that is not a choice of this set.
    fn set_choice(&mut self, name: &str, _value: &str) -> Result<()> {
        Err(unknown_parameter::<Self>(name))
    }

    /// The spec of choice parameter `name`.
    fn choice_spec(name: &str) -> Option<&'static ChoiceSpec> {
        Self::choice_specs().iter().find(|s| s.name == name)
    }

    /// The spec of parameter `name`.
    fn spec(name: &str) -> Option<&'static ParameterSpec> {
        Self::specs().iter().find(|s| s.name == name)
    }

    /// The registry names, in order.
    fn names() -> Vec<&'static str> {
        Self::specs().iter().map(|s| s.name).collect()
    }

    /// Set parameter `name` (not range-checked: see [`ParameterSet::validate_ranges`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an unknown name, with the nearest valid one.
    fn set(&mut self, name: &str, value: f64) -> Result<()> {
        match self.slot(name) {
            Some(slot) => {
                *slot = value;
                Ok(())
            }
            None => match Self::choice_spec(name) {
                Some(choice) => Err(Error::invalid(
                    name,
                    short_value(value),
                    format!("a name, one of {}, not a number", choice.names().join(", ")),
                )),
                None => Err(unknown_parameter::<Self>(name)),
            },
        }
    }

    /// Check every value against its registry range, in registry order.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending parameter and its range.
    fn validate_ranges(&self) -> Result<()> {
        for spec in Self::specs() {
            let value = self.get(spec.name).unwrap_or(f64::NAN);
            spec.check(value)?;
        }
        Ok(())
    }

    /// `name=value` for every parameter in registry order, joined by `sep`
    /// (table and CSV headers).
    ///
    /// Every numeric parameter is listed; the choices (named parts) only away
    /// from their defaults.
    fn describe(&self, sep: &str) -> String {
        let numbers = Self::specs()
            .iter()
            .map(|s| format!("{}={}", s.name, self.get(s.name).unwrap_or(f64::NAN)));
        let choices = Self::choice_specs().iter().filter_map(|c| {
            let v = self.get_choice(c.name)?;
            (v != c.default).then(|| format!("{}={v}", c.name))
        });
        numbers.chain(choices).collect::<Vec<_>>().join(sep)
    }
}

/// The error for a name that is not a parameter of `P`, with the nearest valid one.
pub fn unknown_parameter<P: ParameterSet>(name: &str) -> Error {
    let names = P::names();
    Error::invalid(
        "parameter",
        name,
        format!(
            "one of {} (did you mean `{}`?)",
            names.join(", "),
            nearest_name(name, &names)
        ),
    )
}

#[cfg(feature = "config")]
/// Parse a TOML config of parameter values over the defaults; unknown keys are
/// rejected with the nearest valid name. Values are not range-checked here
/// (see [`ParameterSet::validate_ranges`]), so a config may be completed by flags.
///
/// # Errors
/// [`Error::Config`] for malformed TOML, unknown keys or non-numeric values.
pub fn parse_config_into<P: ParameterSet>(text: &str, base: P) -> Result<P> {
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
    let mut p = base;
    let mut names = P::names();
    names.extend(P::choice_specs().iter().map(|c| c.name));
    for (key, value) in &table {
        if let Some(choice) = P::choice_spec(key) {
            let toml::Value::String(option) = value else {
                return Err(Error::Config {
                    reason: format!(
                        "config key `{key}` must be a string, one of {}, got {}",
                        choice.names().join(", "),
                        value.type_str()
                    ),
                });
            };
            p.set_choice(key, option).map_err(|e| Error::Config {
                reason: format!("config key `{key}`: {e}"),
            })?;
            continue;
        }
        if P::spec(key).is_none() {
            return Err(Error::Config {
                reason: format!(
                    // Escaped: a quoted TOML key may hold a newline (found by fuzzing).
                    "unknown config key `{}` (did you mean `{}`? valid keys: {})",
                    key.escape_debug(),
                    nearest_name(key, &names),
                    names.join(", ")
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

/// The candidate closest to `name`: case and `-`/`_` are ignored, then the
/// Levenshtein distance decides (so `K_P` suggests `k_p`, `kp` suggests `k_p`).
pub fn nearest_name<'a>(name: &str, candidates: &[&'a str]) -> &'a str {
    let canonical = |s: &str| s.to_lowercase().replace('-', "_");
    let name = canonical(name);
    candidates
        .iter()
        .copied()
        .min_by_key(|c| levenshtein(&name, &canonical(c)))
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

/// Declare a model's parameter struct from registry specs: the struct (one
/// `f64` field per spec, in order), its `Default` (the specs' defaults), its
/// registry constant `PARAMETERS` and its [`ParameterSet`] implementation.
/// Serialised, a field whose spec says `omit_at_default` is left out at its default.
#[macro_export]
macro_rules! parameter_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* $field:ident : $spec:path ),* $(,)?
        }
        $( choices {
            $( $(#[$cmeta:meta])* $cfield:ident : $ctype:ty ),* $(,)?
        } )?
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: f64, )*
            $( $( $(#[$cmeta])* pub $cfield: $ctype, )* )?
        }

        impl $name {
            /// The registry of these parameters, in declaration order.
            pub const PARAMETERS: &'static [$crate::models::registry::ParameterSpec] = &[$($spec),*];
            /// The registry of the choice parameters (named parts), in declaration order.
            pub const CHOICES: &'static [$crate::models::registry::ChoiceSpec] = &[
                $( $( <$ctype as $crate::models::registry::Choice>::SPEC, )* )?
            ];
        }

        impl Default for $name {
            fn default() -> Self {
                $name {
                    $( $field: $spec.default, )*
                    $( $( $cfield: <$ctype>::default(), )* )?
                }
            }
        }

        impl $crate::models::registry::ParameterSet for $name {
            fn specs() -> &'static [$crate::models::registry::ParameterSpec] {
                Self::PARAMETERS
            }
            fn get(&self, name: &str) -> Option<f64> {
                match name {
                    $( stringify!($field) => Some(self.$field), )*
                    _ => None,
                }
            }
            fn slot(&mut self, name: &str) -> Option<&mut f64> {
                match name {
                    $( stringify!($field) => Some(&mut self.$field), )*
                    _ => None,
                }
            }
            fn choice_specs() -> &'static [$crate::models::registry::ChoiceSpec] {
                Self::CHOICES
            }
            fn get_choice(&self, name: &str) -> Option<&'static str> {
                match name {
                    $( $( stringify!($cfield) => Some($crate::models::registry::Choice::name(self.$cfield)), )* )?
                    _ => None,
                }
            }
            fn set_choice(&mut self, name: &str, value: &str) -> $crate::Result<()> {
                match name {
                    $( $( stringify!($cfield) => {
                        self.$cfield = <$ctype as $crate::models::registry::Choice>::parse(value)?;
                        Ok(())
                    } )* )?
                    _ => Err($crate::models::registry::unknown_parameter::<Self>(name)),
                }
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
                use serde::ser::SerializeMap;
                let mut map = serializer.serialize_map(None)?;
                $(
                    if !($spec.omit_at_default && self.$field == $spec.default) {
                        map.serialize_entry(stringify!($field), &self.$field)?;
                    }
                )*
                $( $(
                    if self.$cfield != <$ctype>::default() {
                        map.serialize_entry(stringify!($cfield), &self.$cfield)?;
                    }
                )* )?
                map.end()
            }
        }
    };
}

/// The interface parameters shared by every model (the paper's PI controller
/// and spring–mass–damper actuator, Eq. 22f–g, and the parts beyond the
/// paper: PID with derivative filter, compensators, actuators, delay):
/// `with_interface_parameters!(parameter_struct! { … } { structure fields })`
/// appends them to a model's own fields, so they are listed once, and gives
/// the struct its `interface()`.
#[macro_export]
macro_rules! with_interface_parameters {
    ($mac:ident ! { $(#[$meta:meta])* pub struct $name:ident { $($fields:tt)* } }) => {
        $crate::$mac! {
            $(#[$meta])*
            pub struct $name {
                $($fields)*
                /// Actuator mass `Ma` (Eq. 22f), ≥ 0.
                m_a: $crate::models::registry::M_A,
                /// Actuator damping `γa` (Eq. 22f), ≥ 0.
                gamma_a: $crate::models::registry::GAMMA_A,
                /// Actuator stiffness `Ka` (Eq. 22f), ≥ 0.
                k_a: $crate::models::registry::K_A,
                /// Proportional gain `Kp` (Eq. 22g), ≥ 0.
                k_p: $crate::models::registry::K_P,
                /// Integral gain `Ki` (Eq. 22g), ≥ 0.
                k_i: $crate::models::registry::K_I,
                /// Derivative gain `Kd`, ≥ 0 (not in the paper, whose controller is
                /// PI, `Kd = 0`): `C(s) = (Kd s² + Kp s + Ki)/s`.
                k_d: $crate::models::registry::K_D,
                /// PID derivative filter bandwidth `N` (∞: unfiltered).
                n_d: $crate::models::registry::N_D,
                /// Phase-lead ratio `a`.
                lead_ratio: $crate::models::registry::LEAD_RATIO,
                /// Phase-lead time constant `T`.
                lead_time: $crate::models::registry::LEAD_TIME,
                /// Extrapolation compensator's prediction time `τc`.
                extrap_time: $crate::models::registry::EXTRAP_TIME,
                /// Extrapolation compensator's polynomial order `n`.
                extrap_order: $crate::models::registry::EXTRAP_ORDER,
                /// Extrapolation compensator's filter time constant `τf`.
                extrap_filter: $crate::models::registry::EXTRAP_FILTER,
                /// Actuator delay `τd`.
                delay: $crate::models::registry::DELAY,
                /// Order `K` of the delay's Padé approximant.
                pade_order: $crate::models::registry::PADE_ORDER,
                /// RTHS benchmark servo-valve gain `a1β0`.
                rths_a1_beta0: $crate::models::registry::RTHS_A1_BETA0,
                /// RTHS benchmark servo-valve `β1`.
                rths_beta1: $crate::models::registry::RTHS_BETA1,
                /// RTHS benchmark servo-valve `β2`.
                rths_beta2: $crate::models::registry::RTHS_BETA2,
                /// RTHS benchmark control–structure interaction `a2`.
                rths_a2: $crate::models::registry::RTHS_A2,
                /// RTHS benchmark actuator leakage `a3`.
                rths_a3: $crate::models::registry::RTHS_A3,
                /// RTHS benchmark specimen stiffness `ks`.
                rths_k_s: $crate::models::registry::RTHS_K_S,
                /// Seconds per unit of non-dimensional time (RTHS benchmark scaling).
                rths_time_unit: $crate::models::registry::RTHS_TIME_UNIT,
            }
            choices {
                /// The servo controller.
                controller: $crate::models::parts::ControllerKind,
                /// The command compensator.
                compensator: $crate::models::parts::CompensatorKind,
                /// The actuator.
                actuator: $crate::models::parts::ActuatorKind,
                /// How the delay is modelled.
                delay_model: $crate::models::parts::DelayModel,
            }
        }

        impl $name {
            /// The interface's parts from these parameters (see
            /// [`InterfaceParts::from_parameters`]($crate::models::InterfaceParts::from_parameters)).
            ///
            /// # Errors
            /// Non-integer orders.
            pub fn interface_parts(&self) -> $crate::Result<$crate::models::InterfaceParts> {
                $crate::models::InterfaceParts::from_parameters(self)
            }

            /// The interface loop from these parts and gains (the paper's PI
            /// controller with the spring–mass–damper actuator by default).
            ///
            /// # Errors
            /// As [`Interface::from_parts`]($crate::models::Interface::from_parts).
            pub fn interface(&self) -> $crate::Result<$crate::models::Interface> {
                $crate::models::Interface::from_parts(self.interface_parts()?)
            }
        }
    };
}

const NON_NEGATIVE: Range = Range::closed(0.0, 1e6);

/// A gain or coefficient of the interface (shared by every model).
const fn interface_parameter(
    name: &'static str,
    symbol: &'static str,
    meaning: &'static str,
    default: f64,
) -> ParameterSpec {
    ParameterSpec {
        name,
        symbol,
        meaning,
        unit: "-",
        default,
        range: NON_NEGATIVE,
        range_note: "",
        affects_reference: false,
        omit_at_default: false,
    }
}

/// Forcing frequency `Ω` (Eq. 26), shared by every model.
pub const OMEGA: ParameterSpec = ParameterSpec {
    name: "omega",
    symbol: "Ω",
    meaning: "forcing frequency",
    unit: "-",
    default: 1.0,
    range: Range::left_open(0.0, 1e6),
    range_note: "",
    affects_reference: true,
    omit_at_default: false,
};
/// Actuator mass `Ma` (Eq. 22f).
pub const M_A: ParameterSpec = interface_parameter("m_a", "Ma", "actuator mass", 0.5);
/// Actuator damping `γa` (Eq. 22f).
pub const GAMMA_A: ParameterSpec = interface_parameter("gamma_a", "γa", "actuator damping", 25.0);
/// Actuator stiffness `Ka` (Eq. 22f).
pub const K_A: ParameterSpec = interface_parameter("k_a", "Ka", "actuator stiffness", 12.5);
/// Proportional gain `Kp` (Eq. 22g).
pub const K_P: ParameterSpec = interface_parameter("k_p", "Kp", "proportional gain", 10.0);
/// Integral gain `Ki` (Eq. 22g).
pub const K_I: ParameterSpec = interface_parameter("k_i", "Ki", "integral gain", 3.0);
/// Derivative gain `Kd` (PID; beyond the paper).
pub const K_D: ParameterSpec = ParameterSpec {
    omit_at_default: true,
    ..interface_parameter(
        "k_d",
        "Kd",
        "derivative gain (PID; 0 = the paper's PI)",
        0.0,
    )
};

/// A parameter of a part beyond the paper: omitted from output at its default.
const fn part_parameter(
    name: &'static str,
    symbol: &'static str,
    meaning: &'static str,
    default: f64,
    range: Range,
) -> ParameterSpec {
    ParameterSpec {
        name,
        symbol,
        meaning,
        unit: "-",
        default,
        range,
        range_note: "",
        affects_reference: false,
        omit_at_default: true,
    }
}

const POSITIVE: Range = Range::left_open(0.0, 1e6);

/// PID derivative filter bandwidth `N` in `Kd s/(1 + s/N)`; `∞` is the unfiltered PID.
pub const N_D: ParameterSpec = part_parameter(
    "n_d",
    "N",
    "PID derivative filter bandwidth, Kd s/(1 + s/N) (inf = unfiltered)",
    f64::INFINITY,
    Range::AboveOrInfinite(Bound::Open(0.0)),
);
/// Phase-lead ratio `a` of `(1 + a T s)/(1 + T s)`.
pub const LEAD_RATIO: ParameterSpec = part_parameter(
    "lead_ratio",
    "a",
    "phase-lead ratio, K = (1 + a T s)/(1 + T s)",
    2.0,
    POSITIVE,
);
/// Phase-lead time constant `T`.
pub const LEAD_TIME: ParameterSpec =
    part_parameter("lead_time", "T", "phase-lead time constant", 0.03, POSITIVE);
/// Prediction time `τc` of the extrapolation compensator.
pub const EXTRAP_TIME: ParameterSpec = part_parameter(
    "extrap_time",
    "τc",
    "prediction time of the extrapolation compensator",
    0.03,
    Range::closed(0.0, 1e6),
);
/// Polynomial order `n` of the extrapolation compensator.
pub const EXTRAP_ORDER: ParameterSpec = ParameterSpec {
    range_note: "(an integer)",
    ..part_parameter(
        "extrap_order",
        "n",
        "polynomial order of the extrapolation compensator",
        3.0,
        Range::closed(1.0, 4.0),
    )
};
/// Low-pass time constant `τf` that makes the extrapolation proper.
pub const EXTRAP_FILTER: ParameterSpec = part_parameter(
    "extrap_filter",
    "τf",
    "low-pass time constant of the extrapolation compensator (0: none, improper)",
    0.003,
    Range::closed(0.0, 1e6),
);
/// Actuator delay `τd` (non-dimensional time).
pub const DELAY: ParameterSpec = part_parameter(
    "delay",
    "τd",
    "actuator delay: the servo response lags the command by τd",
    0.0,
    Range::closed(0.0, 1e6),
);
/// Order `K` of the Padé approximant of the delay.
pub const PADE_ORDER: ParameterSpec = ParameterSpec {
    range_note: "(an integer)",
    ..part_parameter(
        "pade_order",
        "K",
        "order of the delay's Padé approximant",
        6.0,
        Range::closed(1.0, 10.0),
    )
};
/// RTHS benchmark servo-valve gain `a1β0` (Silva et al. 2020).
pub const RTHS_A1_BETA0: ParameterSpec = part_parameter(
    "rths_a1_beta0",
    "a1β0",
    "RTHS benchmark servo-valve gain (SI units)",
    2.13e13,
    Range::left_open(0.0, 1e20),
);
/// RTHS benchmark servo-valve coefficient `β1`.
pub const RTHS_BETA1: ParameterSpec = part_parameter(
    "rths_beta1",
    "β1",
    "RTHS benchmark servo-valve coefficient (1/s)",
    425.0,
    Range::closed(0.0, 1e12),
);
/// RTHS benchmark servo-valve coefficient `β2`.
pub const RTHS_BETA2: ParameterSpec = part_parameter(
    "rths_beta2",
    "β2",
    "RTHS benchmark servo-valve coefficient (1/s^2)",
    1e5,
    Range::closed(0.0, 1e12),
);
/// RTHS benchmark control–structure interaction coefficient `a2`.
pub const RTHS_A2: ParameterSpec = part_parameter(
    "rths_a2",
    "a2",
    "RTHS benchmark control-structure interaction (N/m)",
    4.23e6,
    Range::closed(0.0, 1e12),
);
/// RTHS benchmark actuator leakage coefficient `a3`.
pub const RTHS_A3: ParameterSpec = part_parameter(
    "rths_a3",
    "a3",
    "RTHS benchmark actuator leakage coefficient (1/s)",
    3.3,
    Range::closed(0.0, 1e12),
);
/// RTHS benchmark specimen stiffness `ks`.
pub const RTHS_K_S: ParameterSpec = part_parameter(
    "rths_k_s",
    "ks",
    "RTHS benchmark specimen stiffness (N/m)",
    1.19e6,
    Range::left_open(0.0, 1e12),
);
/// Seconds per unit of the non-dimensional time `τ = t √(g/ℓ)` (Eq. 22a): `√(ℓ/g)`.
pub const RTHS_TIME_UNIT: ParameterSpec = part_parameter(
    "rths_time_unit",
    "t_u",
    "seconds per unit of non-dimensional time, sqrt(l/g) (RTHS scaling; 1 m rod)",
    0.319_275_428_407_050_5,
    POSITIVE,
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_describe_themselves_as_the_messages_do() {
        assert_eq!(
            Range::left_open(0.0, 1e6).describe("omega"),
            "a number in (0, 1e6]"
        );
        assert_eq!(
            Range::closed(0.0, 1e6).describe("k_i"),
            "a number in [0, 1e6]"
        );
        assert_eq!(
            Range::Symmetric(1e6).describe("mu_bar"),
            "a finite number with |mu_bar| <= 1e6"
        );
        assert!(Range::open(0.0, 1.0).contains(0.5));
        assert!(!Range::open(0.0, 1.0).contains(1.0));
        assert!(!Range::closed(0.0, 1.0).contains(f64::NAN));
        assert!(!Range::Symmetric(1.0).contains(f64::INFINITY));
    }

    #[test]
    fn numbers_print_short() {
        assert_eq!(short(1e-308), "1e-308");
        assert_eq!(short(1e6), "1e6");
        assert_eq!(short(0.5), "0.5");
        assert_eq!(short(1.000000000000001e-11), "1.000000000000001e-11");
    }

    #[test]
    fn derived_numbers_print_to_ten_digits() {
        assert_eq!(approx(500.0 + 20.0 * 0.1), "502");
        assert_eq!(approx(500.000001 - 500.0), "9.999999975e-7");
        assert_eq!(approx(1e-3 / 1e8), "1e-11");
        assert_eq!(approx(f64::NAN), "NaN");
        assert_eq!(approx(2.0 * std::f64::consts::PI), "6.283185307");
    }

    #[test]
    fn nearest_name_ignores_case_and_dashes() {
        let names = ["mu_bar", "l_c", "k_p", "k_i"];
        assert_eq!(nearest_name("K_P", &names), "k_p");
        assert_eq!(nearest_name("kp", &names), "k_p");
        assert_eq!(nearest_name("mu-bar", &names), "mu_bar");
    }
}
