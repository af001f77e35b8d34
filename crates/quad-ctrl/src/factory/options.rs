//! The one string-keyed option parser: controller options by name, as Python keyword
//! arguments, `key=value` command-line pairs and study settings give them.
//!
//! Each getter removes what it reads, so [`Options::finish`] can reject names nobody
//! used (typos) with the list of what is left.

use super::FactoryError;
use std::collections::BTreeMap;

/// A controller option value.
#[derive(Debug, Clone, PartialEq)]
pub enum OptValue {
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
    /// A string.
    Str(String),
    /// A flat sequence of floats (e.g. a diagonal weight).
    Floats(Vec<f64>),
}

impl OptValue {
    /// The kind, for error messages.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Int(_) => "int",
            Self::Float(_) => "float",
            Self::Str(_) => "str",
            Self::Floats(_) => "sequence of floats",
        }
    }

    /// Parse a command-line value: `true` / `false`, an integer, a float (`inf`
    /// included), comma-separated floats, else a string.
    pub fn parse(text: &str) -> Self {
        let t = text.trim();
        match t {
            "true" | "True" => return Self::Bool(true),
            "false" | "False" => return Self::Bool(false),
            _ => {}
        }
        if let Ok(i) = t.parse::<i64>() {
            return Self::Int(i);
        }
        if let Ok(f) = t.parse::<f64>() {
            return Self::Float(f);
        }
        if t.contains(',') {
            let parts: Result<Vec<f64>, _> =
                t.split(',').map(|p| p.trim().parse::<f64>()).collect();
            if let Ok(v) = parts {
                return Self::Floats(v);
            }
        }
        Self::Str(t.to_string())
    }
}

/// Controller options by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    map: BTreeMap<String, OptValue>,
}

impl Options {
    /// Empty options.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add (or replace) an option.
    pub fn insert(&mut self, key: impl Into<String>, value: OptValue) {
        self.map.insert(key.into(), value);
    }

    /// Add (or replace) an option from a `key=value` pair (value parsed by
    /// [`OptValue::parse`]).
    pub fn insert_assignment(&mut self, pair: &str) -> Result<(), FactoryError> {
        let (k, v) = pair
            .split_once('=')
            .ok_or_else(|| FactoryError::BadOption {
                key: "option",
                reason: format!("`{pair}` is not of the form key=value"),
            })?;
        let k = k.trim();
        if k.is_empty() {
            return Err(FactoryError::BadOption {
                key: "option",
                reason: format!("`{pair}` has an empty key"),
            });
        }
        self.insert(k, OptValue::parse(v));
        Ok(())
    }

    /// Whether `key` is present.
    pub fn contains(&self, key: &str) -> bool {
        self.map.contains_key(key)
    }

    /// Whether no option is left.
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    /// Names not yet consumed.
    pub fn keys(&self) -> Vec<String> {
        self.map.keys().cloned().collect()
    }

    /// Take a float option (ints are accepted); must be finite.
    pub fn take_f64(&mut self, key: &'static str) -> Result<Option<f64>, FactoryError> {
        match self.map.remove(key) {
            None => Ok(None),
            Some(OptValue::Float(v)) if v.is_finite() => Ok(Some(v)),
            Some(OptValue::Int(v)) => Ok(Some(v as f64)),
            Some(other) => Err(FactoryError::BadOption {
                key,
                reason: format!("must be a finite number, got {}", describe(&other)),
            }),
        }
    }

    /// Take a float option that may also be `+inf` (e.g. a time limit); not NaN.
    pub fn take_f64_or_inf(&mut self, key: &'static str) -> Result<Option<f64>, FactoryError> {
        match self.map.remove(key) {
            Some(OptValue::Float(v)) if v == f64::INFINITY => Ok(Some(v)),
            Some(v) => {
                self.map.insert(key.to_string(), v);
                self.take_f64(key)
            }
            None => Ok(None),
        }
    }

    /// Take a non-negative integer option.
    pub fn take_usize(&mut self, key: &'static str) -> Result<Option<usize>, FactoryError> {
        match self.map.remove(key) {
            None => Ok(None),
            Some(OptValue::Int(v)) if v >= 0 => {
                usize::try_from(v)
                    .map(Some)
                    .map_err(|_| FactoryError::BadOption {
                        key,
                        reason: format!("is too large: {v}"),
                    })
            }
            Some(other) => Err(FactoryError::BadOption {
                key,
                reason: format!("must be a non-negative integer, got {}", describe(&other)),
            }),
        }
    }

    /// Take a boolean option.
    pub fn take_bool(&mut self, key: &'static str) -> Result<Option<bool>, FactoryError> {
        match self.map.remove(key) {
            None => Ok(None),
            Some(OptValue::Bool(v)) => Ok(Some(v)),
            Some(other) => Err(FactoryError::BadOption {
                key,
                reason: format!("must be a bool, got {}", describe(&other)),
            }),
        }
    }

    /// Take a string option.
    pub fn take_str(&mut self, key: &'static str) -> Result<Option<String>, FactoryError> {
        match self.map.remove(key) {
            None => Ok(None),
            Some(OptValue::Str(v)) => Ok(Some(v)),
            Some(other) => Err(FactoryError::BadOption {
                key,
                reason: format!("must be a str, got {}", describe(&other)),
            }),
        }
    }

    /// Take a vector option of exactly `N` finite floats; a scalar is repeated `N` times.
    pub fn take_vec<const N: usize>(
        &mut self,
        key: &'static str,
    ) -> Result<Option<[f64; N]>, FactoryError> {
        let bad = |reason: String| FactoryError::BadOption { key, reason };
        let v = match self.map.remove(key) {
            None => return Ok(None),
            Some(OptValue::Float(v)) => [v; N],
            Some(OptValue::Int(v)) => [v as f64; N],
            Some(OptValue::Floats(v)) if v.len() == N => {
                let mut a = [0.0; N];
                a.copy_from_slice(&v);
                a
            }
            Some(OptValue::Floats(v)) => {
                return Err(bad(format!("must have {N} entries, got {}", v.len())))
            }
            Some(other) => {
                return Err(bad(format!(
                    "must be a number or {N} numbers, got {}",
                    other.kind()
                )))
            }
        };
        if v.iter().all(|x| x.is_finite()) {
            Ok(Some(v))
        } else {
            Err(bad("contains NaN or inf".into()))
        }
    }

    /// Fail if any option was not consumed by the controller being built.
    pub fn finish(self, controller: &str) -> Result<(), FactoryError> {
        if self.map.is_empty() {
            Ok(())
        } else {
            Err(FactoryError::UnknownOptions {
                controller: controller.to_string(),
                names: self.keys(),
            })
        }
    }
}

/// A value for an error message: its kind, and the value itself when short.
fn describe(v: &OptValue) -> String {
    match v {
        OptValue::Bool(b) => format!("bool {b}"),
        OptValue::Int(i) => format!("int {i}"),
        OptValue::Float(f) => format!("float {f}"),
        OptValue::Str(s) if s.len() <= 40 => format!("str {s:?}"),
        other => other.kind().to_string(),
    }
}
