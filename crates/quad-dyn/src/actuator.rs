//! Rotor dynamics: an optional first-order lag between the commanded and the produced
//! thrust of each rotor,
//!
//! ```text
//! tau f' = f_cmd - f          (tau = 0: the report's model, f = f_cmd instantly)
//! ```
//!
//! discretized exactly over a plant step `h` with the command held:
//! `f(t + h) = f_cmd + (f(t) - f_cmd) e^{-h / tau}`. The plant integrates the rigid body
//! with the **mean** thrust over the step, `f_cmd + (f(t) - f_cmd) (tau / h)(1 - e^{-h/tau})`,
//! so the impulse each rotor delivers over the step is exact.

use crate::error::DynError;
#[cfg(not(feature = "std"))]
use crate::math::Float as _;
use crate::state::Input;

/// First-order rotor lag with time constant `tau` (s); `tau = 0` passes the command through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorLag {
    tau: f64,
    thrust: Input,
    started: bool,
}

impl RotorLag {
    /// A lag with time constant `tau` (s, finite and >= 0). The rotors start at the
    /// first command ([`RotorLag::step`]'s first call).
    pub fn new(tau: f64) -> Result<Self, DynError> {
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(DynError::InvalidArgument {
                name: "motor_tau",
                value: tau,
                reason: "must be finite and >= 0 (s)",
            });
        }
        Ok(Self {
            tau,
            thrust: Input::zeros(),
            started: false,
        })
    }

    /// Time constant (s).
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// The thrust the rotors produce now (N).
    pub fn thrust(&self) -> Input {
        self.thrust
    }

    /// Advance one plant step `h` (s) under the command `cmd` (N); returns the mean
    /// thrust over the step (N), what the rigid body sees. The first call starts the
    /// rotors at `cmd`.
    #[inline]
    pub fn step(&mut self, cmd: &Input, h: f64) -> Input {
        if !self.started || self.tau == 0.0 {
            self.started = true;
            self.thrust = *cmd;
            return *cmd;
        }
        let r = h / self.tau;
        let decay = (-r).exp();
        // (1 - e^{-r}) / r, with its series near r = 0
        let mean_factor = if r < 1e-8 {
            1.0 - 0.5 * r
        } else {
            (1.0 - decay) / r
        };
        let gap = self.thrust - cmd;
        let mean = cmd + gap * mean_factor;
        self.thrust = cmd + gap * decay;
        mean
    }
}
