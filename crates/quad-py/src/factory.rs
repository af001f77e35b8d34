//! The one place where controller names become controllers.
//!
//! `simulate`, `simulate_many` (and the controller classes later) all go through
//! [`build_controller`], so a new controller is wired in by adding one match arm
//! here (and its name to [`CONTROLLERS`]). Everything in this module is pure Rust:
//! options are parsed out of Python beforehand, so controllers can be built with the
//! GIL released and on rayon worker threads.

use nalgebra::Vector3;
use quad_ctrl::andi::{Andi, AndiSettings};
use quad_ctrl::estimation::MeasurementSet;
use quad_ctrl::lqr::{Lqr, LqrSettings};
use quad_ctrl::mpc::{Mpc, MpcSettings};
use quad_ctrl::ndi::{Ndi, NdiSettings};
use quad_ctrl::scenario::Scenario;
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::{Input, Quadrotor, RotorLimits, NU, NX};
use std::collections::BTreeMap;
use std::fmt;

/// Every controller name the factory knows, available or not (in documentation order).
pub const CONTROLLERS: [&str; 5] = ["lqr", "ndi", "andi", "mpc", "open_loop"];

/// The names of [`CONTROLLERS`] that this build can construct (kept in step with the
/// match in [`build_controller`]; a unit test checks both ways).
pub const AVAILABLE: &[&str] = &["lqr", "ndi", "andi", "mpc", "open_loop"];

/// A controller option value, converted from Python.
#[derive(Debug, Clone, PartialEq)]
pub enum OptValue {
    /// `True` / `False`.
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
    fn kind(&self) -> &'static str {
        match self {
            Self::Bool(_) => "bool",
            Self::Int(_) => "int",
            Self::Float(_) => "float",
            Self::Str(_) => "str",
            Self::Floats(_) => "sequence of floats",
        }
    }
}

/// Controller options by name. Each getter removes what it reads, so that
/// [`Options::finish`] can reject the names nobody used (typos).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Options {
    map: BTreeMap<String, OptValue>,
}

impl Options {
    /// Empty options.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add an option.
    pub fn insert(&mut self, key: impl Into<String>, value: OptValue) {
        self.map.insert(key.into(), value);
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
                reason: format!("must be a finite number, got {}", other.kind()),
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
            Some(OptValue::Int(v)) if v >= 0 => Ok(Some(v as usize)),
            Some(other) => Err(FactoryError::BadOption {
                key,
                reason: format!("must be a non-negative integer, got {other:?}"),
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
                reason: format!("must be a bool, got {}", other.kind()),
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
                reason: format!("must be a str, got {}", other.kind()),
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

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum FactoryError {
    /// The name is not one of [`CONTROLLERS`].
    UnknownController(String),
    /// The name is known but its Rust implementation is not wired into this build.
    NotAvailable(&'static str),
    /// An option has the wrong type or value.
    BadOption {
        /// Option name.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Options that the controller does not take.
    UnknownOptions {
        /// Controller name.
        controller: String,
        /// The unused option names.
        names: Vec<String>,
    },
    /// The controller's constructor failed.
    Ctrl(CtrlError),
}

impl fmt::Display for FactoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownController(n) => write!(
                f,
                "unknown controller '{n}': expected one of {}",
                CONTROLLERS.join(", ")
            ),
            Self::NotAvailable(n) => write!(f, "controller '{n}' is not available"),
            Self::BadOption { key, reason } => write!(f, "option `{key}` {reason}"),
            Self::UnknownOptions { controller, names } => write!(
                f,
                "unknown option(s) for controller '{controller}': {}",
                names.join(", ")
            ),
            Self::Ctrl(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for FactoryError {}

impl From<CtrlError> for FactoryError {
    fn from(e: CtrlError) -> Self {
        Self::Ctrl(e)
    }
}

/// Build the controller `name` for `scenario` (its parameters, control rate, rotor
/// limits, reference, sensor noise and initial state), configured by `options`.
/// Every option must be used.
///
/// The controller's model is `scenario.params`; callers that study model mismatch
/// pass a scenario whose `params` are the controller's nominal ones.
///
/// Options per controller (all optional; defaults are the Rust settings' defaults):
/// * `lqr`: `q` (12), `r` (4).
/// * `ndi`: `kp`, `kv`, `ki`, `att_kp`, `att_kd`, `att_ki` (3 each), `integral_limit`,
///   `max_correction_speed`, `att_integral_limit`, `max_tilt`, `min_vertical_force`.
/// * `andi`: the `ndi` options plus `measurement` ("full" | "report"),
///   `wind_compensation` (bool).
/// * `mpc`: `horizon`, `state_constraints`, `vz_max`, `vz_soft`, `soft_penalty`, `q` (12),
///   `r` (4), `relative_to_reference`, `tol`, `max_iter`, `time_limit`,
///   `iterative_refinement`, `fast_path` (bool), and for the fast path's ADMM predictor
///   `admm_max_iter` (0 turns it off) and `admm_sigma`, `offset_free` (bool: the wind
///   UKF's force estimate in the prediction; through `simulate`, which feeds it the
///   measurements).
/// * `open_loop`: `thrust` (4 or a scalar, N).
pub fn build_controller(
    name: &str,
    mut options: Options,
    scenario: &Scenario,
) -> Result<Box<dyn Controller>, FactoryError> {
    scenario.validate()?;
    let model = Quadrotor::new(scenario.params).map_err(CtrlError::from)?;
    let dt = scenario.control_dt();
    let ctrl: Box<dyn Controller> = match name {
        "lqr" => {
            let mut s = LqrSettings {
                dt,
                limits: scenario.limits,
                ..LqrSettings::default()
            };
            if let Some(q) = options.take_vec::<NX>("q")? {
                s.q = q;
            }
            if let Some(r) = options.take_vec::<NU>("r")? {
                s.r = r;
            }
            Box::new(Lqr::new(model, scenario.reference, s)?)
        }
        "ndi" => {
            let s = ndi_settings(&mut options, dt, scenario.limits)?;
            Box::new(Ndi::new(model, scenario.reference, s)?)
        }
        "andi" => {
            let mut s = AndiSettings {
                ndi: ndi_settings(&mut options, dt, scenario.limits)?,
                x0: scenario.x0,
                ..AndiSettings::default()
            };
            s.ukf.dt = dt;
            // The filter's R: the scenario's sensors when every sigma is > 0.
            let n = scenario.sensor_noise;
            if [n.position, n.velocity, n.angle, n.rate]
                .iter()
                .all(|v| *v > 0.0)
            {
                s.ukf.sensor_noise = n;
            }
            if let Some(m) = options.take_str("measurement")? {
                s.ukf.measurement = MeasurementSet::from_name(&m)?;
            }
            if let Some(w) = options.take_bool("wind_compensation")? {
                s.wind_compensation = w;
            }
            Box::new(Andi::new(model, scenario.reference, s)?)
        }
        "mpc" => {
            let s = mpc_settings(&mut options, dt, scenario.limits)?;
            Box::new(Mpc::new(model, scenario.reference, s)?)
        }
        "open_loop" => {
            let thrust = options.take_vec::<4>("thrust")?;
            Box::new(OpenLoop::new(scenario, thrust)?)
        }
        other => return Err(FactoryError::UnknownController(other.to_string())),
    };
    options.finish(name)?;
    Ok(ctrl)
}

/// NDI settings at control period `dt` (s) with the NDI options applied.
pub fn ndi_settings(
    o: &mut Options,
    dt: f64,
    limits: RotorLimits,
) -> Result<NdiSettings, FactoryError> {
    let mut s = NdiSettings {
        dt,
        limits,
        ..NdiSettings::default()
    };
    let v3 = |a: [f64; 3]| Vector3::from(a);
    if let Some(v) = o.take_vec::<3>("kp")? {
        s.kp = v3(v);
    }
    if let Some(v) = o.take_vec::<3>("kv")? {
        s.kv = v3(v);
    }
    if let Some(v) = o.take_vec::<3>("ki")? {
        s.ki = v3(v);
    }
    if let Some(v) = o.take_vec::<3>("att_kp")? {
        s.att_kp = v3(v);
    }
    if let Some(v) = o.take_vec::<3>("att_kd")? {
        s.att_kd = v3(v);
    }
    if let Some(v) = o.take_vec::<3>("att_ki")? {
        s.att_ki = v3(v);
    }
    if let Some(v) = o.take_f64("integral_limit")? {
        s.integral_limit = v;
    }
    if let Some(v) = o.take_f64("max_correction_speed")? {
        s.max_correction_speed = v;
    }
    if let Some(v) = o.take_f64("att_integral_limit")? {
        s.att_integral_limit = v;
    }
    if let Some(v) = o.take_f64("max_tilt")? {
        s.max_tilt = v;
    }
    if let Some(v) = o.take_f64("min_vertical_force")? {
        s.min_vertical_force = v;
    }
    Ok(s)
}

/// MPC settings for `scenario` with the MPC options applied.
pub fn mpc_settings(
    o: &mut Options,
    dt: f64,
    limits: RotorLimits,
) -> Result<MpcSettings, FactoryError> {
    let mut s = MpcSettings {
        dt,
        limits,
        ..MpcSettings::default()
    };
    if let Some(v) = o.take_usize("horizon")? {
        s.horizon = v;
    }
    if let Some(v) = o.take_bool("state_constraints")? {
        s.state_constraints = v;
    }
    if let Some(v) = o.take_f64("vz_max")? {
        s.vz_max = v;
    }
    if let Some(v) = o.take_bool("vz_soft")? {
        s.vz_soft = v;
    }
    if let Some(v) = o.take_f64("soft_penalty")? {
        s.soft_penalty = v;
    }
    if let Some(v) = o.take_vec::<NX>("q")? {
        s.q = v;
    }
    if let Some(v) = o.take_vec::<NU>("r")? {
        s.r = v;
    }
    if let Some(v) = o.take_bool("relative_to_reference")? {
        s.relative_to_reference = v;
    }
    if let Some(v) = o.take_f64("tol")? {
        s.tol = v;
    }
    if let Some(v) = o.take_usize("max_iter")? {
        s.max_iter = u32::try_from(v).map_err(|_| FactoryError::BadOption {
            key: "max_iter",
            reason: "is too large".into(),
        })?;
    }
    if let Some(v) = o.take_f64_or_inf("time_limit")? {
        s.time_limit = v;
    }
    if let Some(v) = o.take_bool("iterative_refinement")? {
        s.iterative_refinement = v;
    }
    if let Some(v) = o.take_bool("fast_path")? {
        s.fast_path = v;
    }
    if let Some(v) = o.take_bool("offset_free")? {
        s.offset_free = v;
    }
    if let Some(v) = o.take_usize("admm_max_iter")? {
        s.fast.admm_max_iter = v;
    }
    if let Some(v) = o.take_f64("admm_sigma")? {
        s.fast.admm_sigma = v;
    }
    Ok(s)
}

/// Open-loop baseline: holds constant rotor thrusts (default: hover, `m g / 4` each).
///
/// Not a flight controller: it is the zero of every comparison (what the wind does
/// to an uncontrolled vehicle) and an exactly predictable run for tests (with no
/// wind, the vehicle stays at rest at the origin).
#[derive(Debug, Clone, Copy)]
pub struct OpenLoop {
    u: Input,
}

impl OpenLoop {
    /// Hold `thrust` (N per rotor; `None` = hover thrust of `scenario.params`).
    pub fn new(scenario: &Scenario, thrust: Option<[f64; 4]>) -> Result<Self, FactoryError> {
        let u = match thrust {
            Some(t) => Input::from_column_slice(&t),
            None => Input::repeat(scenario.params.hover_thrust()),
        };
        if u.iter().all(|f| f.is_finite() && *f >= 0.0) {
            Ok(Self { u })
        } else {
            Err(FactoryError::BadOption {
                key: "thrust",
                reason: "must be finite and >= 0 (N)".into(),
            })
        }
    }
}

impl Controller for OpenLoop {
    fn name(&self) -> &'static str {
        "open_loop"
    }
    fn step(&mut self, _t: f64, _obs: &Observation) -> Result<Input, CtrlError> {
        Ok(self.u)
    }
    fn reset(&mut self) {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_and_unavailable_names() {
        let s = Scenario::s1();
        let e = build_controller("pid", Options::new(), &s).err().unwrap();
        assert!(e.to_string().contains("unknown controller 'pid'"));
        assert_eq!(
            FactoryError::NotAvailable("mpc").to_string(),
            "controller 'mpc' is not available"
        );
    }

    #[test]
    fn available_list_matches_the_factory() {
        let s = Scenario::s1();
        for n in CONTROLLERS {
            let r = build_controller(n, Options::new(), &s);
            let not_available = matches!(r, Err(FactoryError::NotAvailable(_)));
            assert_eq!(AVAILABLE.contains(&n), !not_available, "{n}");
            if AVAILABLE.contains(&n) {
                assert!(r.is_ok(), "{n} must build on S1 with default options");
            }
        }
    }

    #[test]
    fn unused_options_are_rejected() {
        let s = Scenario::s1();
        let mut o = Options::new();
        o.insert("horizn", OptValue::Int(3));
        let e = build_controller("open_loop", o, &s).err().unwrap();
        assert_eq!(
            e.to_string(),
            "unknown option(s) for controller 'open_loop': horizn"
        );
    }

    #[test]
    fn options_reach_the_settings() {
        let s = Scenario::s1();
        let mut o = Options::new();
        o.insert("horizon", OptValue::Int(7));
        o.insert("state_constraints", OptValue::Bool(false));
        o.insert("time_limit", OptValue::Float(f64::INFINITY));
        o.insert("r", OptValue::Float(2e-3));
        let m = mpc_settings(&mut o, s.control_dt(), s.limits).unwrap();
        assert_eq!(m.horizon, 7);
        assert!(!m.state_constraints);
        assert_eq!(m.r, [2e-3; 4]);
        assert!(o.finish("mpc").is_ok());
        let mut o = Options::new();
        o.insert("horizon", OptValue::Int(0));
        let e = build_controller("mpc", o, &s).err().unwrap();
        assert!(e.to_string().contains("horizon"), "{e}");
        let mut o = Options::new();
        o.insert("measurement", OptValue::Str("gps".into()));
        let e = build_controller("andi", o, &s).err().unwrap();
        assert!(e.to_string().contains("measurement"), "{e}");
        let mut o = Options::new();
        o.insert("kp", OptValue::Floats(vec![1.0, -1.0, 1.0]));
        assert!(build_controller("ndi", o, &s).is_err());
    }

    #[test]
    fn option_types_are_checked() {
        let mut o = Options::new();
        o.insert("thrust", OptValue::Str("x".into()));
        o.insert("n", OptValue::Int(-1));
        o.insert("v", OptValue::Floats(vec![1.0, 2.0]));
        assert!(o.take_vec::<4>("thrust").is_err());
        assert!(o.take_usize("n").is_err());
        assert!(o.take_vec::<4>("v").is_err());
        assert!(o.finish("x").is_ok());
    }

    #[test]
    fn open_loop_holds_its_thrust() {
        let s = Scenario::s1();
        let mut o = Options::new();
        o.insert("thrust", OptValue::Floats(vec![1.0, 1.5, 2.0, 2.5]));
        let mut c = build_controller("open_loop", o, &s).unwrap();
        let obs = Observation::perfect(quad_dyn::State::zeros(), Input::zeros());
        assert_eq!(c.step(0.0, &obs).unwrap(), Input::new(1.0, 1.5, 2.0, 2.5));
        let mut neg = Options::new();
        neg.insert("thrust", OptValue::Float(-1.0));
        assert!(build_controller("open_loop", neg, &s).is_err());
    }
}
