//! Floor 4: any controller from its name and options, with defaults consistent with
//! the run it is built for. Python (`simulate`, the controller classes), the figure-8
//! example, the studies and the C ABI all come through here, so an option means the
//! same thing everywhere.
//!
//! Two layers:
//! * typed: [`ControllerSpec`] holds a controller's complete settings struct;
//!   [`ControllerSpec::defaults`] fills it from a [`Setup`] (control period, rotor
//!   limits, sensor noise, vz requirement) and [`ControllerSpec::build`] constructs it;
//! * string-keyed: [`ControllerSpec::parse`] applies [`Options`] (name -> value) on top of
//!   the defaults and rejects names that no setting takes.
//!
//! Options per controller (all optional; defaults are the settings' documented defaults):
//! * `lqr`: `q` (12), `r` (4), `form` (`"envelope"` | `"report"`), `max_tilt`,
//!   `max_correction_speed`, `max_rate`, `max_yaw_rate`.
//! * `ndi`: `kp`, `kv`, `ki`, `att_kp`, `att_kd`, `att_ki` (3 each, or one number),
//!   `integral_limit`, `max_correction_speed`, `att_integral_limit`, `max_tilt`,
//!   `max_rate`, `max_yaw_rate`, `accel_filter_hz`, `min_vertical_force`,
//!   `attitude_feedforward`.
//! * `andi`: the `ndi` options (defaults: [`AndiSettings::default`]), `measurement`
//!   (`"full"` | `"report"`), `wind_compensation`, `wind_model` (`"integrated"`:
//!   [`WindUkfSettings::integrated`], the default | `"random_walk"`: the report's
//!   eq. 6.17 with [`WindUkfSettings::default`]'s random walks).
//! * `mpc`: `horizon`, `state_constraints`, `vz_max`, `vz_soft`, `soft_penalty`, `q` (12),
//!   `r` (4), `relative_to_reference`, `tol`, `max_iter`, `deadline` (s, inf: none;
//!   alias `time_limit`, not both), `max_work` (0: none),
//!   `iterative_refinement`, `fast_path`, `admm_max_iter`, `admm_sigma`, `ipm_max_iter`
//!   (the fast path's interior-point tier, 0: off), `offset_free`,
//!   `tilt_constraints`, `max_tilt`, `rate_constraints`, `max_rate`, `max_yaw_rate`,
//!   `envelope_penalty`, `max_vertical_speed` (m/s, inf: off),
//!   `heading_frame`, `max_position_error` (inf: off), `tilt_compensation`,
//!   `exact_attitude`, `max_yaw_error`.
//! * `open_loop`: `thrust` (4, or one number; N).

pub mod options;

pub use options::{OptValue, Options};

use crate::control::andi::{Andi, AndiSettings};
use crate::control::lqr::{Lqr, LqrForm, LqrSettings};
use crate::control::mpc::{Mpc, MpcSettings};
use crate::control::ndi::{Ndi, NdiSettings};
use crate::control::open_loop::{OpenLoop, OpenLoopSettings};
use crate::control::Controller;
use crate::error::CtrlError;
use crate::estimation::{MeasurementSet, SensorNoise, WindModel, WindUkfSettings};
use crate::sim::Scenario;
use nalgebra::Vector3;
use quad_dyn::{AnyReference, Params, Quadrotor, RotorLimits, State, NU, NX};

/// Every controller name, in documentation order.
pub const CONTROLLERS: [&str; 5] = ["lqr", "ndi", "andi", "mpc", "open_loop"];

/// The controllers the factory builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ControllerKind {
    /// LQR with saturation ([`Lqr`]).
    Lqr,
    /// Nonlinear dynamic inversion ([`Ndi`]).
    Ndi,
    /// Adaptive NDI on the wind filter ([`Andi`]).
    Andi,
    /// Constrained linear MPC ([`Mpc`]).
    Mpc,
    /// Constant thrust ([`OpenLoop`]).
    OpenLoop,
}

impl ControllerKind {
    /// Every kind, in the order of [`CONTROLLERS`].
    pub const ALL: [Self; 5] = [Self::Lqr, Self::Ndi, Self::Andi, Self::Mpc, Self::OpenLoop];

    /// The name (`"lqr"`, `"ndi"`, `"andi"`, `"mpc"`, `"open_loop"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Lqr => "lqr",
            Self::Ndi => "ndi",
            Self::Andi => "andi",
            Self::Mpc => "mpc",
            Self::OpenLoop => "open_loop",
        }
    }

    /// The kind of a name.
    pub fn from_name(name: &str) -> Result<Self, FactoryError> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| FactoryError::UnknownController(name.to_string()))
    }
}

/// Why a controller could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FactoryError {
    /// The name is not one of [`CONTROLLERS`].
    #[error("unknown controller '{0}': expected one of lqr, ndi, andi, mpc, open_loop")]
    UnknownController(String),
    /// An option has the wrong type or value.
    #[error("option `{key}` {reason}")]
    BadOption {
        /// Option name.
        key: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// Options that the controller does not take.
    #[error("unknown option(s) for controller '{controller}': {}", names.join(", "))]
    UnknownOptions {
        /// Controller name.
        controller: String,
        /// The unused option names.
        names: Vec<String>,
    },
    /// The settings are invalid or the controller's construction failed.
    #[error(transparent)]
    Ctrl(#[from] CtrlError),
}

impl From<quad_dyn::DynError> for FactoryError {
    fn from(e: quad_dyn::DynError) -> Self {
        Self::Ctrl(e.into())
    }
}

/// What a controller is built for: its model, actuator limits, control period,
/// reference, the sensors an estimating controller assumes, and the vz requirement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setup {
    /// The controller's model parameters (N, kg, m, ...). For a model-mismatch study
    /// these differ from the plant's.
    pub params: Params,
    /// Rotor limits the controller respects.
    pub limits: RotorLimits,
    /// Control period (s).
    pub dt: f64,
    /// The reference.
    pub reference: AnyReference,
    /// Sensor noise sigmas the wind filter assumes (its `R`).
    pub sensor_noise: SensorNoise,
    /// Vertical-speed requirement (m/s): the MPC's default `vz_max`.
    pub vz_limit: f64,
    /// The start state the controller is told (an estimating controller's initial
    /// estimate of what it does not measure).
    pub x0: State,
}

impl Default for Setup {
    /// The setup of scenario S1.
    fn default() -> Self {
        Self::from_scenario(&Scenario::s1())
    }
}

impl Setup {
    /// The setup a controller gets in `scenario`: its parameters, limits, control period,
    /// reference, sensor noise and vz requirement.
    pub fn from_scenario(scenario: &Scenario) -> Self {
        Self {
            params: scenario.params,
            limits: scenario.limits,
            dt: scenario.control_dt(),
            reference: scenario.reference,
            sensor_noise: scenario.sensor_noise,
            vz_limit: scenario.vz_limit,
            x0: scenario.x0,
        }
    }

    /// The controller's model.
    pub fn model(&self) -> Result<Quadrotor, CtrlError> {
        Ok(Quadrotor::new(self.params)?)
    }

    /// The sensor noise the wind filter assumes: the setup's, with the default sigma for
    /// a block whose sigma is zero (a perfect sensor; an update with `R = 0` is singular).
    pub fn filter_noise(&self) -> SensorNoise {
        let d = SensorNoise::default();
        let n = self.sensor_noise;
        let pick = |v: f64, dv: f64| if v > 0.0 { v } else { dv };
        SensorNoise {
            position: pick(n.position, d.position),
            velocity: pick(n.velocity, d.velocity),
            angle: pick(n.angle, d.angle),
            rate: pick(n.rate, d.rate),
        }
    }
}

/// A controller's complete typed settings. (The variants differ in size; a spec is
/// built once per controller, so it is not boxed.)
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum ControllerSpec {
    /// LQR.
    Lqr(LqrSettings),
    /// NDI.
    Ndi(NdiSettings),
    /// ANDI.
    Andi(AndiSettings),
    /// MPC.
    Mpc(MpcSettings),
    /// Open loop.
    OpenLoop(OpenLoopSettings),
}

impl ControllerSpec {
    /// The kind of controller.
    pub fn kind(&self) -> ControllerKind {
        match self {
            Self::Lqr(_) => ControllerKind::Lqr,
            Self::Ndi(_) => ControllerKind::Ndi,
            Self::Andi(_) => ControllerKind::Andi,
            Self::Mpc(_) => ControllerKind::Mpc,
            Self::OpenLoop(_) => ControllerKind::OpenLoop,
        }
    }

    /// The settings' defaults, made consistent with `setup`: its control period and
    /// rotor limits everywhere, its sensor noise as ANDI's filter noise
    /// ([`Setup::filter_noise`]) and its start state as ANDI's initial estimate, its vz
    /// requirement as the MPC's bound.
    pub fn defaults(kind: ControllerKind, setup: &Setup) -> Self {
        let ndi = NdiSettings {
            dt: setup.dt,
            limits: setup.limits,
            ..NdiSettings::default()
        };
        match kind {
            ControllerKind::Lqr => Self::Lqr(LqrSettings {
                dt: setup.dt,
                limits: setup.limits,
                ..LqrSettings::default()
            }),
            ControllerKind::Ndi => Self::Ndi(ndi),
            ControllerKind::Andi => {
                let mut s = AndiSettings {
                    ndi: NdiSettings {
                        dt: setup.dt,
                        limits: setup.limits,
                        ..AndiSettings::default_ndi()
                    },
                    x0: setup.x0,
                    ..AndiSettings::default()
                };
                s.ukf.dt = setup.dt;
                s.ukf.sensor_noise = setup.filter_noise();
                Self::Andi(s)
            }
            ControllerKind::Mpc => Self::Mpc(MpcSettings {
                dt: setup.dt,
                limits: setup.limits,
                vz_max: setup.vz_limit,
                ..MpcSettings::default()
            }),
            ControllerKind::OpenLoop => Self::OpenLoop(OpenLoopSettings::default()),
        }
    }

    /// The defaults for `setup` with `options` applied (module documentation); every
    /// option must be used. The settings are validated by [`ControllerSpec::build`]
    /// (the controllers' constructors), and here when `validate` is called.
    pub fn parse(
        kind: ControllerKind,
        setup: &Setup,
        mut options: Options,
    ) -> Result<Self, FactoryError> {
        let mut spec = Self::defaults(kind, setup);
        match &mut spec {
            Self::Lqr(s) => {
                if let Some(q) = options.take_vec::<NX>("q")? {
                    s.q = q;
                }
                if let Some(r) = options.take_vec::<NU>("r")? {
                    s.r = r;
                }
                if let Some(f) = options.take_str("form")? {
                    s.form = LqrForm::from_name(&f)?;
                }
                if let Some(v) = options.take_f64("max_tilt")? {
                    s.max_tilt = v;
                }
                if let Some(v) = options.take_f64("max_correction_speed")? {
                    s.max_correction_speed = v;
                }
                if let Some(v) = options.take_f64("max_rate")? {
                    s.max_rate = v;
                }
                if let Some(v) = options.take_f64("max_yaw_rate")? {
                    s.max_yaw_rate = v;
                }
            }
            Self::Ndi(s) => apply_ndi(&mut options, s)?,
            Self::Andi(s) => {
                apply_ndi(&mut options, &mut s.ndi)?;
                if let Some(m) = options.take_str("measurement")? {
                    s.ukf.measurement = MeasurementSet::from_name(&m)?;
                }
                if let Some(w) = options.take_bool("wind_compensation")? {
                    s.wind_compensation = w;
                }
                if let Some(m) = options.take_str("wind_model")? {
                    // each model with its own tuning of the wind's random walks
                    let tuned = match WindModel::from_name(&m)? {
                        WindModel::RandomWalk => WindUkfSettings::default(),
                        WindModel::IntegratedRandomWalk { .. } => WindUkfSettings::integrated(),
                    };
                    s.ukf.wind_model = tuned.wind_model;
                    s.ukf.process_noise = tuned.process_noise;
                    s.ukf.initial_sigma = tuned.initial_sigma;
                }
            }
            Self::Mpc(s) => apply_mpc(&mut options, s)?,
            Self::OpenLoop(s) => {
                if let Some(t) = options.take_vec::<4>("thrust")? {
                    s.thrust = Some(t);
                }
            }
        }
        options.finish(kind.name())?;
        Ok(spec)
    }

    /// The controller's tilt limit (rad); `None` for the open loop.
    pub fn max_tilt(&self) -> Option<f64> {
        match self {
            Self::Lqr(s) => Some(s.max_tilt),
            Self::Ndi(s) => Some(s.max_tilt),
            Self::Andi(s) => Some(s.ndi.max_tilt),
            Self::Mpc(s) => Some(s.max_tilt),
            Self::OpenLoop(_) => None,
        }
    }

    /// The controller's vertical-speed bound (m/s), if it has one: the MPC's `vz_max`
    /// with `state_constraints`, else its envelope bound `max_vertical_speed` when finite.
    pub fn vz_max(&self) -> Option<f64> {
        match self {
            Self::Mpc(s) if s.state_constraints => Some(s.vz_max),
            Self::Mpc(s) if s.max_vertical_speed.is_finite() => Some(s.max_vertical_speed),
            _ => None,
        }
    }

    /// Check the settings (the same check the constructor makes).
    pub fn validate(&self) -> Result<(), CtrlError> {
        match self {
            Self::Lqr(s) => s.validate(),
            Self::Ndi(s) => s.validate(),
            Self::Andi(s) => s.validate(),
            Self::Mpc(s) => s.validate(),
            Self::OpenLoop(s) => OpenLoop::new(&Params::default(), *s).map(|_| ()),
        }
    }

    /// Construct the controller on `setup`'s model and reference.
    pub fn build(&self, setup: &Setup) -> Result<Box<dyn Controller>, CtrlError> {
        let model = setup.model()?;
        let r = setup.reference;
        Ok(match *self {
            Self::Lqr(s) => Box::new(Lqr::new(model, r, s)?),
            Self::Ndi(s) => Box::new(Ndi::new(model, r, s)?),
            Self::Andi(s) => Box::new(Andi::new(model, r, s)?),
            Self::Mpc(s) => Box::new(Mpc::new(model, r, s)?),
            Self::OpenLoop(s) => Box::new(OpenLoop::new(&setup.params, s)?),
        })
    }
}

/// Build the controller `name` for `setup` with `options` (module documentation).
pub fn build(
    name: &str,
    setup: &Setup,
    options: Options,
) -> Result<Box<dyn Controller>, FactoryError> {
    let spec = ControllerSpec::parse(ControllerKind::from_name(name)?, setup, options)?;
    Ok(spec.build(setup)?)
}

fn apply_ndi(o: &mut Options, s: &mut NdiSettings) -> Result<(), FactoryError> {
    let v3 = |a: [f64; 3]| Vector3::from(a);
    for (key, field) in [
        ("kp", &mut s.kp),
        ("kv", &mut s.kv),
        ("ki", &mut s.ki),
        ("att_kp", &mut s.att_kp),
        ("att_kd", &mut s.att_kd),
        ("att_ki", &mut s.att_ki),
    ] {
        if let Some(v) = o.take_vec::<3>(key)? {
            *field = v3(v);
        }
    }
    if let Some(v) = o.take_bool("attitude_feedforward")? {
        s.attitude_feedforward = v;
    }
    for (key, field) in [
        ("integral_limit", &mut s.integral_limit),
        ("max_correction_speed", &mut s.max_correction_speed),
        ("att_integral_limit", &mut s.att_integral_limit),
        ("max_tilt", &mut s.max_tilt),
        ("max_rate", &mut s.max_rate),
        ("max_yaw_rate", &mut s.max_yaw_rate),
        ("accel_filter_hz", &mut s.accel_filter_hz),
        ("min_vertical_force", &mut s.min_vertical_force),
    ] {
        if let Some(v) = o.take_f64(key)? {
            *field = v;
        }
    }
    Ok(())
}

fn apply_mpc(o: &mut Options, s: &mut MpcSettings) -> Result<(), FactoryError> {
    if let Some(v) = o.take_usize("horizon")? {
        s.horizon = v;
    }
    for (key, field) in [
        ("state_constraints", &mut s.state_constraints),
        ("vz_soft", &mut s.vz_soft),
        ("relative_to_reference", &mut s.relative_to_reference),
        ("iterative_refinement", &mut s.iterative_refinement),
        ("fast_path", &mut s.fast_path),
        ("offset_free", &mut s.offset_free),
        ("tilt_constraints", &mut s.tilt_constraints),
        ("rate_constraints", &mut s.rate_constraints),
        ("heading_frame", &mut s.heading_frame),
        ("tilt_compensation", &mut s.tilt_compensation),
        ("exact_attitude", &mut s.exact_attitude),
    ] {
        if let Some(v) = o.take_bool(key)? {
            *field = v;
        }
    }
    for (key, field) in [
        ("vz_max", &mut s.vz_max),
        ("soft_penalty", &mut s.soft_penalty),
        ("tol", &mut s.tol),
        ("admm_sigma", &mut s.fast.admm_sigma),
        ("max_tilt", &mut s.max_tilt),
        ("max_rate", &mut s.max_rate),
        ("max_yaw_rate", &mut s.max_yaw_rate),
        ("envelope_penalty", &mut s.envelope_penalty),
        ("max_yaw_error", &mut s.max_yaw_error),
    ] {
        if let Some(v) = o.take_f64(key)? {
            *field = v;
        }
    }
    if let Some(v) = o.take_vec::<NX>("q")? {
        s.q = v;
    }
    if let Some(v) = o.take_vec::<NU>("r")? {
        s.r = v;
    }
    if let Some(v) = o.take_usize("max_iter")? {
        s.max_iter = u32::try_from(v).map_err(|_| FactoryError::BadOption {
            key: "max_iter",
            reason: format!("is too large: {v}"),
        })?;
    }
    // `time_limit` is the old name of `deadline`; both at once is refused (no silent winner)
    let deadline = o.take_f64_or_inf("deadline")?;
    let time_limit = o.take_f64_or_inf("time_limit")?;
    match (deadline, time_limit) {
        (Some(_), Some(_)) => {
            return Err(FactoryError::BadOption {
                key: "deadline",
                reason: "give either deadline or its alias time_limit, not both".to_string(),
            })
        }
        (Some(v), None) | (None, Some(v)) => s.deadline = v,
        (None, None) => {}
    }
    if let Some(v) = o.take_usize("max_work")? {
        s.max_work = u64::try_from(v).map_err(|_| FactoryError::BadOption {
            key: "max_work",
            reason: format!("is too large: {v}"),
        })?;
    }
    if let Some(v) = o.take_usize("max_shift")? {
        s.max_shift = v;
    }
    if let Some(v) = o.take_f64_or_inf("max_vertical_speed")? {
        s.max_vertical_speed = v;
    }
    if let Some(v) = o.take_f64_or_inf("max_position_error")? {
        s.max_position_error = v;
    }
    if let Some(v) = o.take_usize("admm_max_iter")? {
        s.fast.admm_max_iter = v;
    }
    if let Some(v) = o.take_usize("ipm_max_iter")? {
        s.fast.ipm_max_iter = v;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Observation;
    use quad_dyn::Input;

    #[test]
    fn names_round_trip() {
        for (k, n) in ControllerKind::ALL.iter().zip(CONTROLLERS) {
            assert_eq!(k.name(), n);
            assert_eq!(ControllerKind::from_name(n).unwrap(), *k);
        }
        let e = ControllerKind::from_name("pid").unwrap_err();
        assert!(e.to_string().contains("unknown controller 'pid'"), "{e}");
    }

    #[test]
    fn every_controller_builds_on_s1_and_flies_one_step() {
        let setup = Setup::default();
        let obs = Observation::perfect(State::zeros(), Input::repeat(setup.params.hover_thrust()));
        for n in CONTROLLERS {
            let mut c = build(n, &setup, Options::new()).unwrap();
            assert_eq!(c.name(), n);
            let u = c.step(0.0, &obs).unwrap();
            assert!(u.iter().all(|v| v.is_finite()), "{n}: {u}");
        }
    }

    #[test]
    fn unused_options_are_rejected() {
        let mut o = Options::new();
        o.insert("horizn", OptValue::Int(3));
        let e = build("open_loop", &Setup::default(), o).err().unwrap();
        assert_eq!(
            e.to_string(),
            "unknown option(s) for controller 'open_loop': horizn"
        );
    }

    #[test]
    fn options_reach_the_settings_and_bad_ones_name_themselves() {
        let setup = Setup::default();
        let mut o = Options::new();
        o.insert("horizon", OptValue::Int(7));
        o.insert("state_constraints", OptValue::Bool(false));
        o.insert("time_limit", OptValue::Float(f64::INFINITY));
        o.insert("r", OptValue::Float(2e-3));
        let ControllerSpec::Mpc(m) = ControllerSpec::parse(ControllerKind::Mpc, &setup, o).unwrap()
        else {
            panic!("an MPC spec")
        };
        assert_eq!(m.horizon, 7);
        assert!(!m.state_constraints);
        assert_eq!(m.r, [2e-3; 4]);
        assert_eq!(m.vz_max, setup.vz_limit);
        for (name, key, v) in [
            ("mpc", "horizon", OptValue::Int(0)),
            ("andi", "measurement", OptValue::Str("gps".into())),
            ("ndi", "kp", OptValue::Floats(vec![1.0, -1.0, 1.0])),
            ("open_loop", "thrust", OptValue::Float(-1.0)),
            ("lqr", "q", OptValue::Floats(vec![1.0, 2.0])),
        ] {
            let mut o = Options::new();
            o.insert(key, v);
            let e = build(name, &setup, o).err().unwrap();
            assert!(e.to_string().contains(key), "{name}: {e}");
        }
    }

    #[test]
    fn andi_filter_noise_is_the_scenarios_with_zero_blocks_defaulted() {
        let mut sc = Scenario::s1();
        sc.sensor_noise.position = 0.5;
        sc.sensor_noise.rate = 0.0;
        let setup = Setup::from_scenario(&sc);
        let ControllerSpec::Andi(a) = ControllerSpec::defaults(ControllerKind::Andi, &setup) else {
            panic!("an ANDI spec")
        };
        assert_eq!(a.ukf.sensor_noise.position, 0.5);
        assert_eq!(a.ukf.sensor_noise.rate, SensorNoise::default().rate);
        assert_eq!(a.ukf.sensor_noise.angle, sc.sensor_noise.angle);
    }

    #[test]
    fn command_line_values_parse() {
        assert_eq!(OptValue::parse("true"), OptValue::Bool(true));
        assert_eq!(OptValue::parse("12"), OptValue::Int(12));
        assert_eq!(OptValue::parse("1e-3"), OptValue::Float(1e-3));
        assert_eq!(OptValue::parse("inf"), OptValue::Float(f64::INFINITY));
        assert_eq!(
            OptValue::parse("1,2,3"),
            OptValue::Floats(vec![1.0, 2.0, 3.0])
        );
        assert_eq!(OptValue::parse("full"), OptValue::Str("full".into()));
        let mut o = Options::new();
        assert!(o.insert_assignment("horizon=20").is_ok());
        assert!(o.insert_assignment("horizon").is_err());
        assert_eq!(o.take_usize("horizon").unwrap(), Some(20));
    }
}
