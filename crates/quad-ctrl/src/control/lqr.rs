//! LQR with saturation, the report's baseline (Project Part A, Tables 4.1-6.1).
//!
//! Discrete LQR on the hover linearization discretized (zero-order hold) at the
//! control period, with the report's weights (eq. 4.30-4.31). It tracks the
//! reference position, velocity and yaw, `x_ref = [p_ref, v_ref, 0, 0, psi_ref, 0, 0, 0]`.
//!
//! # Two forms ([`LqrForm`])
//! * [`LqrForm::Report`]: the report's law, `u = u_hover - K (x - x_ref)` clamped per rotor
//!   to the rotor limits. Linear, so a large error asks for a large tilt: from a 3 m
//!   offset at hover it flips the vehicle.
//! * [`LqrForm::Envelope`] (the default): the same gain, made safe over the flight
//!   envelope ([`crate::control::envelope`]):
//!   1. **heading frame**: the horizontal position and velocity errors are rotated into
//!      the current heading and the yaw error is wrapped to `(-pi, pi]`
//!      ([`crate::control::heading`]), so the yaw-0 design is exact at any yaw;
//!   2. **bounded approach speed**: the position error the gain sees is limited per axis
//!      so that the speed it asks for at the velocity loop's equilibrium,
//!      `(k_p / k_v) e_p`, stays within `max_correction_speed` (the NDI's rule), and the
//!      yaw error so that the yaw rate it asks for, `(k_psi / k_r) e_psi`, stays within
//!      `max_yaw_rate`; after the tilt governor, the roll and pitch errors relative to the
//!      attitude the translation asks for are limited the same way by `max_rate`;
//!   3. **tilt governor**: at the attitude loop's equilibrium the translational part of
//!      the error asks for the roll and pitch `eta_eq = -K_eta^-1 K_trans e_trans` (read
//!      off the gain in wrench coordinates, `K_w = M K`); when `|eta_eq|` exceeds
//!      [`TILT_GOVERNOR`] `max_tilt`, the horizontal translational error is scaled down so
//!      that it does not (the direction of the correction is kept);
//!   4. **moments at the real attitude**: the Euler accelerations the moments ask for in
//!      the hover model are realized exactly at the current attitude
//!      ([`crate::control::attitude`]); **collective for tilt**: the thrust is divided by
//!      `cos phi cos theta` (with the cosine floored at `cos max_tilt`), so a tilted
//!      vehicle does not sink;
//!   5. **allocation with priority** roll/pitch > yaw > collective
//!      ([`crate::control::allocation::allocate`]) instead of clamping each rotor, so a
//!      saturated collective never takes the moments away.
//!
//!   Near hover (small errors) steps 2, 3 and 5 are inactive and step 4 is second order:
//!   the law is the report's.

use super::allocation::allocate;
use super::attitude::realize_hover_moments;
use super::controller::{Controller, Observation};
use super::envelope::{
    validate_max_rate, validate_max_tilt, EnvelopeState, DEFAULT_MAX_RATE, DEFAULT_MAX_TILT,
    DEFAULT_MAX_YAW_RATE,
};
use super::heading::{into_heading, wrap_angle};
use super::setpoint::{Setpoint, DEFAULT_SETPOINT_ROWS, SETPOINT_COLUMNS};
use crate::error::{check_obs, CtrlError};
use crate::linalg::dare;
use nalgebra::SMatrix;
use quad_dyn::{
    discrete_hover_model, AnyReference, Input, MatA, MatB, Params, Quadrotor, Reference,
    RotorLimits, State, NU, NX,
};

/// The report's state weights, eq. 4.30: `diag(100,100,50, 5,5,5, 15,15,15, 1,1,1)`.
pub const REPORT_Q: [f64; NX] = [
    100.0, 100.0, 50.0, 5.0, 5.0, 5.0, 15.0, 15.0, 15.0, 1.0, 1.0, 1.0,
];
/// The report's input weights, eq. 4.31: `diag(1e-3, 1e-3, 1e-3, 1e-3)` (1/N^2).
pub const REPORT_R: [f64; NU] = [1e-3; NU];

/// Fraction of `max_tilt` that the envelope form's tilt governor lets the translational
/// error ask for: the rest is headroom for the attitude loop's transient and for the
/// initial attitude error (measured on the envelope study, docs/controllers.md).
pub const TILT_GOVERNOR: f64 = 1.0;

/// Which LQR law (module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum LqrForm {
    /// The report's law, clamped per rotor.
    Report,
    /// Heading frame, tilt governor, tilt-compensated collective, prioritized allocation.
    #[default]
    Envelope,
}

impl LqrForm {
    /// Name (`"report"`, `"envelope"`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Report => "report",
            Self::Envelope => "envelope",
        }
    }

    /// Parse `"report" | "envelope"`.
    pub fn from_name(name: &str) -> Result<Self, CtrlError> {
        match name {
            "report" => Ok(Self::Report),
            "envelope" => Ok(Self::Envelope),
            _ => Err(CtrlError::InvalidSetting {
                name: "form",
                reason: "must be one of report, envelope",
            }),
        }
    }
}

/// Settings of [`Lqr`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrSettings {
    /// Diagonal state weights (SI units of the state squared, inverse). Default [`REPORT_Q`].
    pub q: [f64; NX],
    /// Diagonal input weights (1/N^2). Default [`REPORT_R`].
    pub r: [f64; NU],
    /// Control period (s). Default 0.02 (50 Hz).
    pub dt: f64,
    /// Rotor limits the command is clamped to. Default 0.25x..1.75x hover speed.
    pub limits: RotorLimits,
    /// The law. Default [`LqrForm::Envelope`].
    pub form: LqrForm,
    /// Tilt limit of the envelope form's governor (rad), in `(0, 1.24]`. Default
    /// [`DEFAULT_MAX_TILT`] = 1.15 ([`crate::control::envelope`]).
    pub max_tilt: f64,
    /// Largest speed the envelope form asks for to close a position error, per axis
    /// (m/s), finite and > 0. Default 3: at 2 (NDI's value) a start far away in the gust
    /// holds its position error against the gust instead of closing it (the form has no
    /// integral action), measured on the envelope study (docs/controllers.md).
    pub max_correction_speed: f64,
    /// Largest roll / pitch rate the envelope form asks for (rad/s), finite and > 0.
    /// Default [`DEFAULT_MAX_RATE`] = 8.
    pub max_rate: f64,
    /// Largest yaw rate the envelope form asks for to close a yaw error (rad/s), finite
    /// and > 0. Default [`DEFAULT_MAX_YAW_RATE`] = 3.
    pub max_yaw_rate: f64,
}

impl Default for LqrSettings {
    fn default() -> Self {
        Self {
            q: REPORT_Q,
            r: REPORT_R,
            dt: 0.02,
            limits: RotorLimits::default(),
            form: LqrForm::Envelope,
            max_tilt: DEFAULT_MAX_TILT,
            max_correction_speed: 3.0,
            max_rate: DEFAULT_MAX_RATE,
            max_yaw_rate: DEFAULT_MAX_YAW_RATE,
        }
    }
}

/// Check the weights and period of a linear-quadratic design (LQR and MPC share it):
/// every `q` finite and >= 0, every `r` finite and > 0 (R positive definite), `dt`
/// finite and > 0.
pub fn validate_lq(q: &[f64; NX], r: &[f64; NU], dt: f64) -> Result<(), CtrlError> {
    if !q.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Err(CtrlError::InvalidSetting {
            name: "q",
            reason: "every state weight must be finite and >= 0",
        });
    }
    if !r.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(CtrlError::InvalidSetting {
            name: "r",
            reason: "every input weight must be finite and > 0 (R positive definite)",
        });
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(CtrlError::InvalidSetting {
            name: "dt",
            reason: "must be finite and > 0",
        });
    }
    Ok(())
}

impl LqrSettings {
    /// Check weights (Q >= 0, R > 0, finite), dt > 0, the limits and `max_tilt`.
    pub fn validate(&self) -> Result<(), CtrlError> {
        validate_lq(&self.q, &self.r, self.dt)?;
        self.limits.validate()?;
        validate_max_tilt(self.max_tilt)?;
        validate_max_rate(self.max_rate)?;
        validate_max_rate(self.max_yaw_rate).map_err(|_| CtrlError::InvalidSetting {
            name: "max_yaw_rate",
            reason: "must be finite and > 0 (rad/s)",
        })?;
        if !(self.max_correction_speed.is_finite() && self.max_correction_speed > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "max_correction_speed",
                reason: "must be finite and > 0 (m/s)",
            });
        }
        Ok(())
    }
}

/// The discrete LQ design at hover, computed once and shared by [`Lqr`], the MPC's
/// terminal weight and its fast path: the zero-order-hold model `(Ad, Bd)` at `dt`,
/// the DARE solution `P` and the gain `K` (`u = u_hover - K (x - x_ref)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrDesign {
    /// Discrete state matrix at the control period.
    pub ad: MatA,
    /// Discrete input matrix at the control period (N of thrust deviation per rotor).
    pub bd: MatB,
    /// DARE solution, the cost-to-go of the infinite-horizon problem.
    pub p: MatA,
    /// Optimal gain `K = (R + Bd' P Bd)^-1 Bd' P Ad`.
    pub k: SMatrix<f64, NU, NX>,
    /// Hover thrusts (N), the linearization's input.
    pub u_hover: Input,
}

impl LqrDesign {
    /// Linearize `model` at hover with yaw `yaw` (rad), discretize at `dt` (s), solve
    /// the DARE for the diagonal weights `q`, `r`.
    pub fn new(
        model: &Quadrotor,
        yaw: f64,
        q: &[f64; NX],
        r: &[f64; NU],
        dt: f64,
    ) -> Result<Self, CtrlError> {
        validate_lq(q, r, dt)?;
        let (ad, bd) = discrete_hover_model(model, yaw, dt)?;
        let qm = SMatrix::<f64, NX, NX>::from_diagonal(&State::from_column_slice(q));
        let rm = SMatrix::<f64, NU, NU>::from_diagonal(&Input::from_column_slice(r));
        let sol = dare(&ad, &bd, &qm, &rm)?;
        Ok(Self {
            ad,
            bd,
            p: sol.p,
            k: sol.k,
            u_hover: model.hover_input(),
        })
    }

    /// The unsaturated LQR law `u_hover - K (x - x_ref)` (N).
    #[inline]
    pub fn law(&self, x: &State, x_ref: &State) -> Input {
        self.u_hover - self.k * (x - x_ref)
    }
}

/// Discrete-time LQR tracking controller with saturation.
#[derive(Debug, Clone)]
pub struct Lqr {
    params: Params,
    settings: LqrSettings,
    reference: Setpoint,
    design: LqrDesign,
    /// The gain in wrench coordinates, `K_w = M K` (rows T, Mx, My, Mz).
    k_wrench: SMatrix<f64, NU, NX>,
    /// The mixer `M` (wrench = M u).
    mixer: quad_dyn::Mixer,
    /// The model (the attitude correction of the envelope form).
    model: Quadrotor,
    saturated_steps: u64,
    envelope: EnvelopeState,
}

impl Lqr {
    /// Build the controller: linearize at hover (yaw 0), discretize at `settings.dt`,
    /// solve the DARE.
    pub fn new(
        model: Quadrotor,
        reference: AnyReference,
        settings: LqrSettings,
    ) -> Result<Self, CtrlError> {
        settings.validate()?;
        let design = LqrDesign::new(&model, 0.0, &settings.q, &settings.r, settings.dt)?;
        let reference = Setpoint::new(reference, settings.dt, DEFAULT_SETPOINT_ROWS);
        Ok(Self::from_design(&model, reference, design, settings))
    }

    /// The controller of an existing design (the MPC's fallback shares its design);
    /// `settings` give the form, limits and tilt limit (their `q`, `r`, `dt` are the
    /// design's).
    pub fn from_design(
        model: &Quadrotor,
        reference: Setpoint,
        design: LqrDesign,
        settings: LqrSettings,
    ) -> Self {
        let mixer = *model.mixer();
        let mut k_wrench = SMatrix::<f64, NU, NX>::zeros();
        for j in 0..NX {
            let col = Input::from_iterator(design.k.column(j).iter().copied());
            k_wrench.set_column(j, &mixer.wrench(&col));
        }
        Self {
            params: *model.params(),
            settings,
            reference,
            design,
            k_wrench,
            mixer,
            model: *model,
            saturated_steps: 0,
            envelope: EnvelopeState::NotRun,
        }
    }

    /// The design (model, `P`, `K`).
    pub fn design(&self) -> &LqrDesign {
        &self.design
    }

    /// The reference tracked (built-in or set at run time).
    pub fn reference(&self) -> &Setpoint {
        &self.reference
    }

    /// Mutable access to the reference, for [`Setpoint::set_hover`] and
    /// [`Setpoint::set_reference`] and the step's [`Setpoint::begin_step`].
    pub fn reference_mut(&mut self) -> &mut Setpoint {
        &mut self.reference
    }

    /// Hold `position` (m), yaw 0 ([`Setpoint::set_hover`]).
    pub fn set_hover(&mut self, position: &nalgebra::Vector3<f64>) -> Result<(), CtrlError> {
        self.reference.set_hover(position)
    }

    /// Track setpoint rows `[x y z vx vy vz yaw]` ([`Setpoint::set_reference`]).
    pub fn set_reference(&mut self, rows: &[[f64; SETPOINT_COLUMNS]]) -> Result<(), CtrlError> {
        self.reference.set_reference(rows)
    }

    /// The command for the true state `x` at time `t` (s), within the rotor limits (N),
    /// and whether a limit was active (a rotor clamped, the governor or the allocation
    /// limiting). `x` and `t` must be finite.
    #[inline]
    pub fn command(&self, t: f64, x: &State) -> (Input, bool) {
        let x_ref = self.reference.sample(t).state();
        match self.settings.form {
            LqrForm::Report => self
                .settings
                .limits
                .saturate(&self.params, &self.law(x, &x_ref)),
            LqrForm::Envelope => self.envelope_law(x, &x_ref),
        }
    }

    /// The envelope form (module documentation).
    fn envelope_law(&self, x: &State, x_ref: &State) -> (Input, bool) {
        let psi = x[8];
        let mut e = x - x_ref;
        into_heading(&mut e, psi);
        e[8] = wrap_angle(e[8]);
        let kw = &self.k_wrench;
        // bounded approach speed: position error limited per axis so that the speed the
        // gain asks for, (k_p / k_v) e_p, stays within max_correction_speed (pitch row
        // for x, roll row for y, thrust row for z)
        let v_max = self.settings.max_correction_speed;
        let mut governed = false;
        for (pos, vel, row, v_max) in [
            (0usize, 3usize, 2usize, v_max),
            (1, 4, 1, v_max),
            (2, 5, 0, v_max),
            (8, 11, 3, self.settings.max_yaw_rate),
        ] {
            let ratio = (kw[(row, vel)] / kw[(row, pos)]).abs();
            if ratio.is_finite() && ratio > 0.0 {
                let e_max = v_max * ratio;
                if e[pos].abs() > e_max {
                    e[pos] = e_max.copysign(e[pos]);
                    governed = true;
                }
            }
        }
        // tilt governor: the roll / pitch the translational error asks for
        let trans = [0usize, 1, 3, 4];
        let demand = |row: usize, col: usize, e: &State| -> f64 {
            -trans.iter().map(|&j| kw[(row, j)] * e[j]).sum::<f64>() / kw[(row, col)]
        };
        let (phi_eq, theta_eq) = (demand(1, 6, &e), demand(2, 7, &e));
        let asked = phi_eq.hypot(theta_eq);
        let cap = TILT_GOVERNOR * self.settings.max_tilt;
        let tilt_governed = asked.is_finite() && asked > cap;
        governed |= tilt_governed;
        if tilt_governed {
            let k = cap / asked;
            for j in trans {
                e[j] *= k;
            }
        }
        // bounded roll / pitch rate: the attitude error relative to the governed target,
        // e_eta - eta_eq, is limited so that the rate it asks for, (k_eta / k_rate) times
        // it, stays within max_rate
        for (row, angle, rate) in [(1usize, 6usize, 9usize), (2, 7, 10)] {
            let eq = demand(row, angle, &e);
            let ratio = (kw[(row, rate)] / kw[(row, angle)]).abs();
            if eq.is_finite() && ratio.is_finite() && ratio > 0.0 {
                let a_max = self.settings.max_rate * ratio;
                let a = e[angle] - eq;
                if a.abs() > a_max {
                    e[angle] = eq + a_max.copysign(a);
                    governed = true;
                }
            }
        }
        // wrench of the law, its moments realized at the real attitude, collective
        // compensated for the tilt
        let w = self.mixer.wrench(&self.design.u_hover) - kw * e;
        let mut w = realize_hover_moments(&self.model, x, &w);
        let cos_tilt = (x[6].cos() * x[7].cos()).max(self.settings.max_tilt.cos());
        w[0] /= cos_tilt;
        let p = &self.params;
        let lim = &self.settings.limits;
        let (u, sat) = allocate(p, lim.thrust_min(p), lim.thrust_max(p), &w);
        (u, sat || governed)
    }

    /// The settings.
    pub fn settings(&self) -> &LqrSettings {
        &self.settings
    }

    /// Feedback gain `K` (4 x 12), `u = u_hover - K (x - x_ref)`.
    pub fn gain(&self) -> &SMatrix<f64, NU, NX> {
        &self.design.k
    }

    /// DARE solution `P` (12 x 12), the cost-to-go of the discrete problem.
    pub fn cost_to_go(&self) -> &SMatrix<f64, NX, NX> {
        &self.design.p
    }

    /// Number of steps whose command was limited (a rotor clamped; in the envelope form
    /// also the tilt governor or the allocation).
    pub fn saturated_steps(&self) -> u64 {
        self.saturated_steps
    }

    /// The unsaturated LQR law for a state and a reference state.
    #[inline]
    pub fn law(&self, x: &State, x_ref: &State) -> Input {
        self.design.law(x, x_ref)
    }
}

impl Controller for Lqr {
    fn name(&self) -> &'static str {
        "lqr"
    }

    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        check_obs("state", obs.state.as_slice())?;
        check_obs("time", &[t])?;
        self.envelope =
            EnvelopeState::of(&obs.state, self.settings.max_tilt, self.settings.max_rate);
        let (u, clamped) = self.command(t, &obs.state);
        if clamped {
            self.saturated_steps += 1;
        }
        Ok(u)
    }

    fn reset(&mut self) {
        self.saturated_steps = 0;
        self.envelope = EnvelopeState::NotRun;
    }

    fn envelope(&self) -> EnvelopeState {
        self.envelope
    }
}
