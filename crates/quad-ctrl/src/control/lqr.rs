//! LQR with saturation, the report's baseline (Project Part A, Tables 4.1-6.1).
//!
//! Discrete LQR on the hover linearization discretized (zero-order hold) at the
//! control period, with the report's weights (eq. 4.30-4.31). It tracks the
//! reference position, velocity and yaw:
//! ```text
//! u = u_hover - K (x - x_ref),   x_ref = [p_ref, v_ref, 0, 0, psi_ref, 0, 0, 0]
//! ```
//! and the command is clamped to the rotor limits (the plant would clamp it anyway;
//! clamping here keeps the controller's output within its own actuator model).

use super::controller::{Controller, Observation};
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
}

impl Default for LqrSettings {
    fn default() -> Self {
        Self {
            q: REPORT_Q,
            r: REPORT_R,
            dt: 0.02,
            limits: RotorLimits::default(),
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
    /// Check weights (Q >= 0, R > 0, finite), dt > 0 and the limits.
    pub fn validate(&self) -> Result<(), CtrlError> {
        validate_lq(&self.q, &self.r, self.dt)?;
        self.limits.validate()?;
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
    limits: RotorLimits,
    reference: AnyReference,
    design: LqrDesign,
    saturated_steps: u64,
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
        Ok(Self::from_design(
            &model,
            reference,
            design,
            settings.limits,
        ))
    }

    /// The controller of an existing design (the MPC's fallback shares its design).
    pub fn from_design(
        model: &Quadrotor,
        reference: AnyReference,
        design: LqrDesign,
        limits: RotorLimits,
    ) -> Self {
        Self {
            params: *model.params(),
            limits,
            reference,
            design,
            saturated_steps: 0,
        }
    }

    /// The design (model, `P`, `K`).
    pub fn design(&self) -> &LqrDesign {
        &self.design
    }

    /// The reference.
    pub fn reference(&self) -> &AnyReference {
        &self.reference
    }

    /// The saturated LQR command for the true state `x` at time `t` (s): the law,
    /// clamped to the rotor limits (N). `x` and `t` must be finite.
    #[inline]
    pub fn command(&self, t: f64, x: &State) -> (Input, bool) {
        let x_ref = self.reference.sample(t).state();
        self.limits.saturate(&self.params, &self.law(x, &x_ref))
    }

    /// Feedback gain `K` (4 x 12), `u = u_hover - K (x - x_ref)`.
    pub fn gain(&self) -> &SMatrix<f64, NU, NX> {
        &self.design.k
    }

    /// DARE solution `P` (12 x 12), the cost-to-go of the discrete problem.
    pub fn cost_to_go(&self) -> &SMatrix<f64, NX, NX> {
        &self.design.p
    }

    /// Number of steps whose command was clamped by the rotor limits.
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
        let (u, clamped) = self.command(t, &obs.state);
        if clamped {
            self.saturated_steps += 1;
        }
        Ok(u)
    }

    fn reset(&mut self) {
        self.saturated_steps = 0;
    }
}
