//! A parameter's value as configs, sweeps, study files and journal keys hold
//! it: a number, a named option, or a file by its content.
//!
//! One type for all of them, so that whatever sets a model's parameters
//! (a config file, a sweep's fixed values, a study's `[parameters]` or axis)
//! sets the choices (`compensator = "lead"`) as it sets the numbers, and so
//! that a key derived from the values (a journal's) changes whenever any of
//! them does.

use super::registry::{short, unknown_parameter, ParameterSet};
#[cfg(feature = "config")]
use super::registry::{ChoiceSpec, ParameterSpec};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// A parameter's value.
///
/// Serialised untagged: a number as a JSON number (so a numeric value writes
/// exactly what an `f64` wrote), an option as a string, a file as
/// `{"path": …, "content_hash": …}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ParameterValue {
    /// A numeric parameter's value.
    Number(f64),
    /// A choice parameter's option, by name (`lead`).
    Choice(String),
    /// A file-valued parameter (a structure, a record): its path and content hash.
    File(FileValue),
}

/// A file given as a parameter's value. Results depend on its bytes, not on
/// where it lies: keys use [`FileValue::content_hash`] alone.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileValue {
    /// The path as given.
    pub path: String,
    /// A hash of the file's bytes (FNV-1a, 64 bits, hex).
    pub content_hash: String,
}

impl ParameterValue {
    /// The value as messages and CSV headers print it: a number short, an
    /// option by name, a file by path.
    pub fn describe(&self) -> String {
        match self {
            ParameterValue::Number(v) => short(*v),
            ParameterValue::Choice(name) => name.clone(),
            ParameterValue::File(f) => f.path.clone(),
        }
    }

    /// The same value with a file's path blanked: what a key of the results
    /// hashes (moving or renaming a file changes no result).
    pub fn keyed(&self) -> ParameterValue {
        match self {
            ParameterValue::File(f) => ParameterValue::File(FileValue {
                path: String::new(),
                content_hash: f.content_hash.clone(),
            }),
            v => v.clone(),
        }
    }

    /// What kind of value this is, in words (`a number`, `a name`, `a file`).
    pub fn kind(&self) -> &'static str {
        match self {
            ParameterValue::Number(_) => "a number",
            ParameterValue::Choice(_) => "a name",
            ParameterValue::File(_) => "a file",
        }
    }
}

/// As written into reports and headers: a number as Rust prints an `f64`
/// (shortest round-trip), an option by name, a file by path.
impl std::fmt::Display for ParameterValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParameterValue::Number(v) => write!(f, "{v}"),
            ParameterValue::Choice(name) => f.write_str(name),
            ParameterValue::File(file) => f.write_str(&file.path),
        }
    }
}

impl From<f64> for ParameterValue {
    fn from(v: f64) -> Self {
        ParameterValue::Number(v)
    }
}

/// What kind of value a model's parameter `name` takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ValueKind {
    /// A registry number.
    Number,
    /// One of a choice's options.
    Choice,
}

/// Typed access to a model's parameters: every parameter, numeric or choice,
/// read and written as a [`ParameterValue`].
pub trait ParameterValues: ParameterSet {
    /// The kind of parameter `name`, if it belongs to this set.
    fn kind_of(name: &str) -> Option<ValueKind> {
        if Self::spec(name).is_some() {
            Some(ValueKind::Number)
        } else if Self::choice_spec(name).is_some() {
            Some(ValueKind::Choice)
        } else {
            None
        }
    }

    /// Every parameter name, the numbers in registry order, then the choices.
    fn all_names() -> Vec<&'static str> {
        let mut names = Self::names();
        names.extend(Self::choice_specs().iter().map(|c| c.name));
        names
    }

    /// The value of parameter `name`, if it belongs to this set.
    fn value(&self, name: &str) -> Option<ParameterValue> {
        self.get(name).map(ParameterValue::Number).or_else(|| {
            self.get_choice(name)
                .map(|c| ParameterValue::Choice(c.into()))
        })
    }

    /// Every parameter and its value: the numbers in registry order, then the choices.
    fn values(&self) -> Vec<(String, ParameterValue)> {
        Self::all_names()
            .into_iter()
            .filter_map(|name| Some((name.to_string(), self.value(name)?)))
            .collect()
    }

    /// Set parameter `name` to `value` (numbers are not range-checked here:
    /// see [`ParameterSet::validate_ranges`]; options are checked).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an unknown name (with the nearest), a
    /// value of the wrong kind (a name for a number, a number for a choice, a
    /// file where this model takes none) or an unknown option.
    fn set_value(&mut self, name: &str, value: &ParameterValue) -> Result<()> {
        match (Self::kind_of(name), value) {
            (Some(ValueKind::Number), ParameterValue::Number(v)) => self.set(name, *v),
            (Some(ValueKind::Choice), ParameterValue::Choice(option)) => {
                self.set_choice(name, option)
            }
            (Some(ValueKind::Choice), ParameterValue::Number(v)) => self.set(name, *v),
            (Some(ValueKind::Number), v) => Err(Error::invalid(
                name,
                v.describe().escape_debug(),
                format!("a number, not {}", v.kind()),
            )),
            (Some(ValueKind::Choice), v @ ParameterValue::File(_)) => Err(Error::invalid(
                name,
                v.describe().escape_debug(),
                format!(
                    "a name, {}",
                    Self::choice_spec(name).map_or(String::new(), |c| c.expected())
                ),
            )),
            (None, _) => Err(unknown_parameter::<Self>(name)),
        }
    }
}

impl<P: ParameterSet> ParameterValues for P {}

/// A TOML value as the value of parameter `key` of `P`, or why it cannot be
/// (`must be a number, got string`): see [`from_toml_in`].
///
/// # Errors
/// The reason, without the key (the caller says where the key was).
#[cfg(feature = "config")]
pub fn from_toml<P: ParameterSet>(
    key: &str,
    value: &toml::Value,
) -> std::result::Result<ParameterValue, String> {
    from_toml_in(P::specs(), P::choice_specs(), key, value)
}

/// A TOML value as the value of parameter `key` among a model's registry
/// numbers and choices: a number (float or integer) for a numeric parameter,
/// a string naming one of the options for a choice.
///
/// # Errors
/// The reason, without the key (the caller says where the key was).
#[cfg(feature = "config")]
pub fn from_toml_in(
    numbers: &[ParameterSpec],
    choices: &[ChoiceSpec],
    key: &str,
    value: &toml::Value,
) -> std::result::Result<ParameterValue, String> {
    if let Some(spec) = choices.iter().find(|c| c.name == key) {
        let toml::Value::String(option) = value else {
            return Err(format!(
                "must be a string, one of {}, got {}",
                spec.names().join(", "),
                value.type_str()
            ));
        };
        return match spec.index(option) {
            Ok(_) => Ok(ParameterValue::Choice(option.clone())),
            Err(Error::InvalidParameter { expected, .. }) => Err(format!(
                "is `{}`, not an option: expected {expected}",
                option.escape_debug()
            )),
            Err(e) => Err(e.to_string()),
        };
    }
    if !numbers.iter().any(|s| s.name == key) {
        return Err("is not a parameter of this model".into());
    }
    match value {
        toml::Value::Float(f) => Ok(ParameterValue::Number(*f)),
        toml::Value::Integer(i) => Ok(ParameterValue::Number(*i as f64)),
        other => Err(format!("must be a number, got {}", other.type_str())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::Parameters;

    #[test]
    fn numbers_serialise_as_the_f64_they_replace() {
        let v = ParameterValue::Number(0.7);
        assert_eq!(serde_json::to_string(&v).unwrap(), "0.7");
        assert_eq!(
            serde_json::to_string(&("k_i", ParameterValue::from(3.0))).unwrap(),
            serde_json::to_string(&("k_i", 3.0)).unwrap()
        );
        let back: ParameterValue = serde_json::from_str("\"lead\"").unwrap();
        assert_eq!(back, ParameterValue::Choice("lead".into()));
        let file = ParameterValue::File(FileValue {
            path: "a/frame.toml".into(),
            content_hash: "0123".into(),
        });
        let json = serde_json::to_string(&file).unwrap();
        assert_eq!(serde_json::from_str::<ParameterValue>(&json).unwrap(), file);
        assert_eq!(
            serde_json::to_string(&file.keyed()).unwrap(),
            "{\"path\":\"\",\"content_hash\":\"0123\"}"
        );
    }

    #[test]
    fn choices_and_numbers_are_set_alike() {
        let mut p = Parameters::default();
        p.set_value("compensator", &ParameterValue::Choice("lead".into()))
            .unwrap();
        p.set_value("k_p", &ParameterValue::Number(4.0)).unwrap();
        assert_eq!(p.get_choice("compensator"), Some("lead"));
        assert_eq!(p.value("k_p"), Some(ParameterValue::Number(4.0)));
        let all = p.values();
        assert!(all.contains(&("compensator".into(), ParameterValue::Choice("lead".into()))));
        assert!(all.contains(&("controller".into(), ParameterValue::Choice("pi".into()))));
        assert_eq!(
            all.len(),
            Parameters::PARAMETERS.len() + Parameters::CHOICES.len()
        );
    }

    #[test]
    fn a_value_of_the_wrong_kind_names_the_parameter() {
        let mut p = Parameters::default();
        let e = p
            .set_value("k_p", &ParameterValue::Choice("lead".into()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("k_p") && e.contains("a number, not a name"),
            "{e}"
        );
        let e = p
            .set_value("compensator", &ParameterValue::Number(1.0))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("compensator") && e.contains("one of none"),
            "{e}"
        );
        let e = p
            .set_value("compensator", &ParameterValue::Choice("leed".into()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `lead`"), "{e}");
        let e = p
            .set_value("k_ii", &ParameterValue::Number(1.0))
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean `k_i`"), "{e}");
    }

    #[cfg(feature = "config")]
    #[test]
    fn toml_values_are_typed_by_the_registry() {
        let v = |key: &str, text: &str| {
            let table: toml::Table = format!("x = {text}").parse().unwrap();
            from_toml::<Parameters>(key, &table["x"])
        };
        assert_eq!(v("k_i", "3"), Ok(ParameterValue::Number(3.0)));
        assert_eq!(v("k_i", "2.5"), Ok(ParameterValue::Number(2.5)));
        assert_eq!(
            v("compensator", "\"lead\""),
            Ok(ParameterValue::Choice("lead".into()))
        );
        assert_eq!(
            v("l_c", "\"x\""),
            Err("must be a number, got string".into())
        );
        assert!(v("compensator", "1")
            .unwrap_err()
            .starts_with("must be a string, one of none"));
        assert!(v("compensator", "\"leed\"")
            .unwrap_err()
            .contains("did you mean `lead`"));
    }
}
