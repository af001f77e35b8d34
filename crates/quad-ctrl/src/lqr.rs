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

use crate::controller::{Controller, Observation};
use crate::error::{check_obs, CtrlError};
use crate::linalg::{dare, DareSolution};
use crate::sim::reference_state;
use nalgebra::SMatrix;
use quad_dyn::{
    discrete_hover_model, AnyReference, Input, Params, Quadrotor, Reference, RotorLimits, State,
    NU, NX,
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

impl LqrSettings {
    /// Check weights (Q >= 0, R > 0, finite), dt > 0 and the limits.
    pub fn validate(&self) -> Result<(), CtrlError> {
        if !self.q.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "q",
                reason: "every state weight must be finite and >= 0",
            });
        }
        if !self.r.iter().all(|v| v.is_finite() && *v > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "r",
                reason: "every input weight must be finite and > 0",
            });
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "dt",
                reason: "must be finite and > 0",
            });
        }
        self.limits.validate()?;
        Ok(())
    }
}

/// Discrete-time LQR tracking controller with saturation.
#[derive(Debug, Clone)]
pub struct Lqr {
    params: Params,
    limits: RotorLimits,
    reference: AnyReference,
    u_hover: Input,
    dare: DareSolution<NX, NU>,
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
        let (ad, bd) = discrete_hover_model(&model, 0.0, settings.dt)?;
        let q = SMatrix::<f64, NX, NX>::from_diagonal(&State::from_column_slice(&settings.q));
        let r = SMatrix::<f64, NU, NU>::from_diagonal(&Input::from_column_slice(&settings.r));
        let dare = dare(&ad, &bd, &q, &r)?;
        Ok(Self {
            params: *model.params(),
            limits: settings.limits,
            reference,
            u_hover: model.hover_input(),
            dare,
            saturated_steps: 0,
        })
    }

    /// Feedback gain `K` (4 x 12), `u = u_hover - K (x - x_ref)`.
    pub fn gain(&self) -> &SMatrix<f64, NU, NX> {
        &self.dare.k
    }

    /// DARE solution `P` (12 x 12), the cost-to-go of the discrete problem.
    pub fn cost_to_go(&self) -> &SMatrix<f64, NX, NX> {
        &self.dare.p
    }

    /// Number of steps whose command was clamped by the rotor limits.
    pub fn saturated_steps(&self) -> u64 {
        self.saturated_steps
    }

    /// The unsaturated LQR law for a state and a reference state.
    #[inline]
    pub fn law(&self, x: &State, x_ref: &State) -> Input {
        self.u_hover - self.dare.k * (x - x_ref)
    }
}

impl Controller for Lqr {
    fn name(&self) -> &'static str {
        "lqr"
    }

    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        check_obs("state", obs.state.as_slice())?;
        check_obs("time", &[t])?;
        let x_ref = reference_state(&self.reference.sample(t));
        let u = self.law(&obs.state, &x_ref);
        let (u, clamped) = self.limits.saturate(&self.params, &u);
        if clamped {
            self.saturated_steps += 1;
        }
        Ok(u)
    }

    fn reset(&mut self) {
        self.saturated_steps = 0;
    }
}
