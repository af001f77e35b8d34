//! Adaptive NDI (ANDI), the report's chapter 6.3: [`Ndi`] with the same gains, run
//! on the estimates of the 15-state wind UKF ([`WindUkf`]), with the estimated wind
//! force compensated.
//!
//! # Law
//! At every control instant `t_k`, with only `obs.measurement` and `obs.last_input`:
//! 1. `predict(u_{k-1})` with the thrusts applied over the last period (skipped at
//!    the first instant, when nothing has been applied yet);
//! 2. `update(y_k)` with the noisy measurement;
//! 3. the NDI law ([`Ndi::command`]) on the estimate `x_hat` with the estimated wind
//!    `F_hat` compensated. Eq. 6.18-6.20 in exact force-vector form: the commanded
//!    force is `F = m (a_d + g e3) + A v_hat - F_hat`, so `F_hat` enters the attitude
//!    reference (6.19-6.20) through the direction of `F` and the thrust (6.18) through
//!    the `vz` row of the inversion, whose drift `f(x_hat)` holds `F_hat / m`.
//!    The report's forms are the `psi* = 0`, `phi* = 0` special cases of this (see
//!    [`crate::ndi`]).
//!
//! # Defined behaviour on bad data (counted in [`Controller::fallback_count`])
//! * Measurement update fails (non-finite measurement, numerical failure): the
//!   update is skipped, the step runs on the prediction alone.
//! * `last_input` non-finite: the prediction uses ANDI's own previous command
//!   instead (it is within the rotor limits, so the plant applied it unchanged).
//! * Time update fails numerically: the previous estimate is held for this step.
//! * The estimate itself non-finite (never seen; the UKF repairs its covariance):
//!   the filter is restarted at the measurement if that is finite, otherwise the step
//!   returns [`CtrlError::NonFiniteObservation`].
//!
//! A command is never non-finite.

use crate::controller::{Controller, Observation};
use crate::error::CtrlError;
use crate::estimation::{WindUkf, WindUkfSettings};
use crate::ndi::{Ndi, NdiInternals, NdiSettings};
use nalgebra::Vector3;
use quad_dyn::{AnyReference, Input, Quadrotor, State};

/// Settings of [`Andi`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AndiSettings {
    /// NDI gains and limits. Default: [`NdiSettings::default`] (the same gains as NDI).
    pub ndi: NdiSettings,
    /// Filter settings. Default: [`WindUkfSettings::default`] (full measurement set).
    /// `ukf.dt` must equal `ndi.dt`.
    pub ukf: WindUkfSettings,
    /// Initial state estimate. Default: at rest at the origin (S1's start).
    pub x0: State,
    /// Compensate the estimated wind (eq. 6.18-6.20). Default true; false runs NDI on
    /// the estimates alone (to isolate what the compensation buys).
    pub wind_compensation: bool,
}

impl Default for AndiSettings {
    fn default() -> Self {
        Self {
            ndi: NdiSettings::default(),
            ukf: WindUkfSettings::default(),
            x0: State::zeros(),
            wind_compensation: true,
        }
    }
}

impl AndiSettings {
    /// Check both parts, `x0` finite, and `ukf.dt == ndi.dt`.
    pub fn validate(&self) -> Result<(), CtrlError> {
        self.ndi.validate()?;
        self.ukf.validate()?;
        if !self.x0.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::InvalidSetting {
                name: "x0",
                reason: "must be finite",
            });
        }
        if (self.ukf.dt - self.ndi.dt).abs() > 1e-12 * self.ndi.dt {
            return Err(CtrlError::InvalidSetting {
                name: "ukf.dt",
                reason: "must equal ndi.dt (the filter predicts one control period)",
            });
        }
        Ok(())
    }
}

/// Adaptive NDI: UKF estimates plus wind compensation (report ch. 6.3).
#[derive(Debug, Clone)]
pub struct Andi {
    ndi: Ndi,
    ukf: WindUkf,
    settings: AndiSettings,
    primed: bool,
    last_cmd: Input,
    fallbacks: u64,
    skipped_updates: u64,
}

impl Andi {
    /// Build the controller; fails if the settings are invalid.
    pub fn new(
        model: Quadrotor,
        reference: AnyReference,
        settings: AndiSettings,
    ) -> Result<Self, CtrlError> {
        settings.validate()?;
        Ok(Self {
            ndi: Ndi::new(model, reference, settings.ndi)?,
            ukf: WindUkf::new(model, settings.ukf, settings.x0)?,
            settings,
            primed: false,
            last_cmd: model.hover_input(),
            fallbacks: 0,
            skipped_updates: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &AndiSettings {
        &self.settings
    }

    /// The filter.
    pub fn filter(&self) -> &WindUkf {
        &self.ukf
    }

    /// What the NDI law computed at the last step.
    pub fn last_internals(&self) -> &NdiInternals {
        self.ndi.last_internals()
    }

    /// Steps whose measurement update was skipped (a subset of the fallbacks).
    pub fn skipped_updates(&self) -> u64 {
        self.skipped_updates
    }
}

impl Controller for Andi {
    fn name(&self) -> &'static str {
        "andi"
    }

    /// Filter `obs.measurement` with `obs.last_input`, then NDI on the estimate with
    /// the wind compensated. Does not read `obs.state`.
    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        if self.primed {
            let u_prev = if obs.last_input.iter().all(|v| v.is_finite()) {
                obs.last_input
            } else {
                self.fallbacks += 1;
                self.last_cmd
            };
            if self.ukf.predict(&u_prev).is_err() {
                // numerical failure in the time update: hold the last estimate
                self.fallbacks += 1;
            }
        }
        self.primed = true;
        if self.ukf.update(&obs.measurement).is_err() {
            self.fallbacks += 1;
            self.skipped_updates += 1;
        }
        let wind = if self.settings.wind_compensation {
            self.ukf.wind()
        } else {
            Vector3::zeros()
        };
        let u = match self.ndi.command(t, &self.ukf.state(), &wind) {
            Ok(u) => u,
            Err(e) => {
                // non-finite estimate: restart the filter at the measurement if possible
                if !obs.measurement.iter().all(|v| v.is_finite()) {
                    return Err(e);
                }
                self.fallbacks += 1;
                self.ukf.reset(&obs.measurement)?;
                self.ndi.command(t, &self.ukf.state(), &Vector3::zeros())?
            }
        };
        self.last_cmd = u;
        Ok(u)
    }

    /// Integrators cleared, filter restarted at `settings.x0`, counters cleared.
    fn reset(&mut self) {
        self.ndi.reset_state();
        // x0 was validated at construction, so the restart cannot fail.
        let _ = self.ukf.reset(&self.settings.x0);
        self.primed = false;
        self.last_cmd = self.ndi.model().hover_input();
        self.fallbacks = 0;
        self.skipped_updates = 0;
    }

    fn wind_estimate(&self) -> Option<Vector3<f64>> {
        Some(self.ukf.wind())
    }

    fn state_estimate(&self) -> Option<State> {
        Some(self.ukf.state())
    }

    fn fallback_count(&self) -> u64 {
        self.fallbacks + self.ndi.fallback_count()
    }
}
