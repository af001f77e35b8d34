//! The one interface every controller implements.

use super::envelope::EnvelopeState;
use crate::error::CtrlError;
use nalgebra::Vector3;
use quad_dyn::{Input, State};

/// What the closed-loop runner hands a controller at each control instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// True state. LQR, MPC and NDI use it, as in the report.
    pub state: State,
    /// Noisy measurement of every state component, sampled at the control rate
    /// (same layout as [`State`]). Estimating controllers (ANDI) use only this,
    /// through their measurement model, which picks the components it sees.
    pub measurement: State,
    /// Rotor thrusts applied over the last control period, after the actuator
    /// limits (N). Estimators use it for their prediction step.
    pub last_input: Input,
}

impl Observation {
    /// An observation whose measurement is `state` itself (a perfect sensor), with
    /// `last_input` the thrusts applied over the last control period (N).
    pub fn perfect(state: State, last_input: Input) -> Self {
        Self {
            state,
            measurement: state,
            last_input,
        }
    }
}

/// A feedback controller, stepped once per control period (the period is one of its
/// settings, chosen at construction).
///
/// Contract:
/// * `step` returns finite rotor thrusts (N) within the controller's own actuator
///   model, or an error when the observation itself is unusable (non-finite). It
///   never returns a non-finite command: when an internal solver or filter fails the
///   controller applies its documented fallback and counts it in its status.
/// * `step` performs no heap allocation after construction (tested per controller;
///   the MPC's QP solver makes a small constant number per solve, see its docs).
pub trait Controller: Send {
    /// Short name (`"lqr"`, `"ndi"`, `"andi"`, `"mpc"`).
    fn name(&self) -> &'static str;

    /// Compute the command to hold over the next control period, at time `t` (s).
    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError>;

    /// Forget all internal state (integrators, estimates, warm starts).
    fn reset(&mut self);

    /// Estimated external force (N, inertial), for controllers that estimate it.
    fn wind_estimate(&self) -> Option<Vector3<f64>> {
        None
    }

    /// Estimated state, for controllers that estimate it.
    fn state_estimate(&self) -> Option<State> {
        None
    }

    /// Number of steps on which a fallback was applied (solver or filter failure).
    fn fallback_count(&self) -> u64 {
        0
    }

    /// Where the state of the last step was with respect to this controller's tilt and
    /// rate limits ([`EnvelopeState`]); `NotRun` before the first step, and for
    /// controllers without limits (the open loop).
    fn envelope(&self) -> EnvelopeState {
        EnvelopeState::NotRun
    }
}
