//! The per-step log of a closed-loop run and the run's outcome.
//!
//! The log is preallocated for the whole run, after a size check against
//! [`MAX_LOG_BYTES`]: a request that would not fit is an error before anything is
//! allocated, never an abort.

use super::metrics::Metrics;
use crate::error::CtrlError;
use nalgebra::Vector3;
use quad_dyn::{Input, State};

/// Largest log one run may allocate (bytes): 2 GiB, about 6.7 million control steps
/// (37 hours of flight at 50 Hz). The Python bindings copy the log into numpy arrays
/// once more.
pub const MAX_LOG_BYTES: u128 = 2 << 30;

/// Everything logged at each control instant (arrays of equal length, one row per control step).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimLog {
    /// Time of the control instant (s).
    pub t: Vec<f64>,
    /// True state at the control instant.
    pub x: Vec<State>,
    /// Reference state at the control instant: position, velocity, yaw; other entries 0
    /// ([`quad_dyn::RefPoint::state`]).
    pub x_ref: Vec<State>,
    /// Rotor thrusts applied over the following control period, after the limits (N).
    pub u: Vec<Input>,
    /// Rotor speeds of `u` (rpm).
    pub rpm: Vec<Input>,
    /// True external force at the control instant (N, inertial), without the noise part.
    pub wind: Vec<Vector3<f64>>,
    /// The controller's wind estimate (N), if it estimates one.
    pub wind_est: Option<Vec<Vector3<f64>>>,
    /// Whether any rotor was at an actuator limit (clamped by the plant or by the controller).
    pub saturated: Vec<bool>,
    /// Wall-clock time spent in `Controller::step` (s).
    pub compute_time: Vec<f64>,
}

fn reserve<T>(v: &mut Vec<T>, n: usize) -> Result<(), CtrlError> {
    v.try_reserve_exact(n).map_err(|_| CtrlError::TooLarge {
        what: "the log (the allocator refused it)",
        bytes: (n as u128) * (core::mem::size_of::<T>() as u128),
        limit: MAX_LOG_BYTES,
    })
}

impl SimLog {
    /// Bytes one logged step takes (with the wind estimate).
    pub const BYTES_PER_STEP: u128 = (3 * core::mem::size_of::<f64>()
        + 2 * core::mem::size_of::<State>()
        + 2 * core::mem::size_of::<Input>()
        + 2 * core::mem::size_of::<Vector3<f64>>()
        + core::mem::size_of::<bool>()) as u128;

    /// Bytes a log of `steps` steps takes.
    pub fn bytes_for(steps: u128) -> u128 {
        steps.saturating_mul(Self::BYTES_PER_STEP)
    }

    /// An empty log with room for `steps` steps, after checking its size against
    /// [`MAX_LOG_BYTES`] (`what` names the argument that sized it). An allocator
    /// refusal is an error too.
    pub fn with_capacity(
        steps: usize,
        wind_est: bool,
        what: &'static str,
    ) -> Result<Self, CtrlError> {
        let bytes = Self::bytes_for(steps as u128);
        if bytes > MAX_LOG_BYTES {
            return Err(CtrlError::TooLarge {
                what,
                bytes,
                limit: MAX_LOG_BYTES,
            });
        }
        let mut log = Self::default();
        reserve(&mut log.t, steps)?;
        reserve(&mut log.x, steps)?;
        reserve(&mut log.x_ref, steps)?;
        reserve(&mut log.u, steps)?;
        reserve(&mut log.rpm, steps)?;
        reserve(&mut log.wind, steps)?;
        if wind_est {
            let mut w = Vec::new();
            reserve(&mut w, steps)?;
            log.wind_est = Some(w);
        }
        reserve(&mut log.saturated, steps)?;
        reserve(&mut log.compute_time, steps)?;
        Ok(log)
    }

    /// Number of logged steps.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was logged.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// The outcome of a run: the log, a summary, and what went wrong if anything.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Per-step log.
    pub log: SimLog,
    /// Summary metrics over the logged steps.
    pub metrics: Metrics,
    /// Control steps on which the controller returned an error; the plant then held
    /// the previous command.
    pub controller_errors: u64,
    /// Steps on which the controller applied its internal fallback.
    pub fallbacks: u64,
    /// True if the run stopped early because the state became non-finite or left
    /// [`super::DIVERGENCE_RADIUS`] (10 km from the origin; the log ends there).
    pub diverged: bool,
}
