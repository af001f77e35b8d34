//! The wind filter as a controller drives it: one call per control instant, with one
//! priming rule and one set of fallbacks, shared by ANDI and the offset-free MPC.
//!
//! # Per control instant ([`WindEstimator::observe`])
//! 1. **First instant** (after construction or [`WindEstimator::reset`]): the filter
//!    restarts with the measured components of its measurement set taken from the
//!    measurement and the others from its initial estimate, zero wind and the initial
//!    covariance; nothing has been applied yet, so there is no time update. A
//!    non-finite measured component leaves the filter at its initial estimate.
//! 2. **Later instants**: time update with the thrusts applied over the last period;
//!    when those are non-finite, with the controller's own previous command instead
//!    (within the rotor limits, so the plant applied it unchanged). A numerical
//!    failure of the time update holds the previous estimate.
//! 3. Measurement update; a failure (non-finite measured component, numerical) skips it.
//! 4. An estimate that is non-finite after all this (never seen: the UKF repairs its
//!    covariance) restarts the filter as in 1.
//!
//! Every fallback is counted ([`WindEstimator::fallbacks`]); the estimate returned is
//! always the filter's current one.

use super::wind_ukf::WindUkf;
use crate::error::CtrlError;
use nalgebra::Vector3;
use quad_dyn::{Input, State};

/// The wind filter with its priming and fallback rules (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct WindEstimator {
    ukf: WindUkf,
    initial: State,
    primed: bool,
    fallbacks: u64,
    skipped_updates: u64,
}

impl WindEstimator {
    /// Drive `ukf`; its current estimate is the initial estimate of the components its
    /// measurement set does not measure (and of all of them when the first measurement
    /// is unusable).
    pub fn new(ukf: WindUkf) -> Self {
        let initial = ukf.state();
        Self {
            ukf,
            initial,
            primed: false,
            fallbacks: 0,
            skipped_updates: 0,
        }
    }

    /// One control instant: `measurement` (state layout; the filter reads the
    /// components of its measurement set), `applied` the thrusts applied over the last
    /// period (N), `own_last` the controller's own last command (N), used when
    /// `applied` is non-finite.
    pub fn observe(&mut self, measurement: &State, applied: &Input, own_last: &Input) {
        let measured = self.ukf.settings().measurement.indices();
        let finite_y = measured.iter().all(|&i| measurement[i].is_finite());
        let mut start = self.initial;
        for &i in measured {
            start[i] = measurement[i];
        }
        if !self.primed {
            self.primed = true;
            if finite_y && self.ukf.reset(&start).is_err() {
                self.fallbacks += 1;
            }
        } else {
            let u = if applied.iter().all(|v| v.is_finite()) {
                applied
            } else {
                self.fallbacks += 1;
                own_last
            };
            if self.ukf.predict(u).is_err() {
                self.fallbacks += 1;
            }
        }
        if self.ukf.update(measurement).is_err() {
            self.fallbacks += 1;
            self.skipped_updates += 1;
        }
        let finite_estimate = self.ukf.is_finite();
        if !finite_estimate && finite_y && self.ukf.reset(&start).is_ok() {
            self.fallbacks += 1;
        }
    }

    /// Back to the state after construction: the next instant primes the filter again;
    /// counters cleared.
    pub fn reset(&mut self) {
        // `initial` was the filter's estimate at construction, finite by construction.
        let _ = self.ukf.reset(&self.initial);
        self.primed = false;
        self.fallbacks = 0;
        self.skipped_updates = 0;
    }

    /// Restart the filter at `x` now (zero wind, initial covariance).
    pub fn restart_at(&mut self, x: &State) -> Result<(), CtrlError> {
        self.ukf.reset(x)?;
        self.primed = true;
        Ok(())
    }

    /// Estimated external force (N, inertial).
    pub fn wind(&self) -> Vector3<f64> {
        self.ukf.wind()
    }

    /// Estimated quadrotor state.
    pub fn state(&self) -> State {
        self.ukf.state()
    }

    /// The filter.
    pub fn filter(&self) -> &WindUkf {
        &self.ukf
    }

    /// Instants on which a fallback of the module documentation was applied.
    pub fn fallbacks(&self) -> u64 {
        self.fallbacks
    }

    /// Instants whose measurement update was skipped (a subset of the fallbacks).
    pub fn skipped_updates(&self) -> u64 {
        self.skipped_updates
    }
}
