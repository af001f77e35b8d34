//! Open-loop baseline: constant rotor thrusts (default: hover, `m g / 4` each).
//!
//! Not a flight controller: it is the zero of every comparison (what the wind does to
//! an uncontrolled vehicle) and an exactly predictable run for tests (with no wind, the
//! vehicle stays at rest where it started).

use super::controller::{Controller, Observation};
use crate::error::CtrlError;
use quad_dyn::{Input, Params};

/// Settings of [`OpenLoop`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OpenLoopSettings {
    /// Thrust held on each rotor (N); `None` = the hover thrust of the model. Default `None`.
    pub thrust: Option<[f64; 4]>,
}

/// Holds constant rotor thrusts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoop {
    u: Input,
}

impl OpenLoop {
    /// Hold `settings.thrust` (every entry finite and >= 0, N), or the hover thrust of `params`.
    pub fn new(params: &Params, settings: OpenLoopSettings) -> Result<Self, CtrlError> {
        let u = match settings.thrust {
            Some(t) => Input::from_column_slice(&t),
            None => Input::repeat(params.hover_thrust()),
        };
        if u.iter().all(|f| f.is_finite() && *f >= 0.0) {
            Ok(Self { u })
        } else {
            Err(CtrlError::InvalidSetting {
                name: "thrust",
                reason: "must be finite and >= 0 (N)",
            })
        }
    }

    /// The thrusts held (N).
    pub fn thrust(&self) -> Input {
        self.u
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
