//! Adaptive NDI (ANDI), the report's chapter 6.3: [`Ndi`] with NDI's inner loop and a
//! slower horizontal outer loop ([`AndiSettings::default_ndi`]), run on the estimates of
//! the wind UKF ([`WindUkf`], by default the 18-state integrated-random-walk model,
//! [`WindUkfSettings::integrated`]), with the estimated wind force compensated and its
//! estimated rate fed forward into the attitude.
//!
//! # Law
//! At every control instant `t_k`, with only `obs.measurement` and `obs.last_input`:
//! 1. `predict(u_{k-1})` with the thrusts applied over the last period (skipped at
//!    the first instant, when nothing has been applied yet);
//! 2. `update(y_k)` with the noisy measurement;
//! 3. the NDI law ([`Ndi::command_with_wind_rate`]) on the estimate `x_hat` with the
//!    estimated wind `F_hat` compensated (and its rate `D_hat` in the attitude
//!    feed-forward). Eq. 6.18-6.20 in exact force-vector form: the commanded
//!    force is `F = m (a_d + g e3) + A v_hat - F_hat`, so `F_hat` enters the attitude
//!    reference (6.19-6.20) through the direction of `F` and the thrust (6.18) through
//!    the `vz` row of the inversion, whose drift `f(x_hat)` holds `F_hat / m`.
//!    The report's forms are the `psi* = 0`, `phi* = 0` special cases of this (see
//!    [`super::ndi`]).
//!
//! # Defined behaviour on bad data
//! The filter is driven by [`WindEstimator`] (the same priming and fallbacks as the
//! offset-free MPC): it starts at the first measurement, predicts with the applied
//! thrusts (its own last command when those are non-finite), skips a failed update,
//! and restarts at the measurement if its estimate ever becomes non-finite; each of
//! these is counted in [`Controller::fallback_count`]. Only when the estimate and the
//! measurement are both non-finite does the step return
//! [`CtrlError::NonFiniteObservation`].
//!
//! A command is never non-finite.

use super::controller::{Controller, Observation};
use super::ndi::{Ndi, NdiInternals, NdiSettings};
use crate::error::CtrlError;
use crate::estimation::{WindEstimator, WindUkf, WindUkfSettings};
use nalgebra::Vector3;
use quad_dyn::{AnyReference, Input, Quadrotor, State};

/// Settings of [`Andi`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AndiSettings {
    /// NDI gains and limits. Default: [`AndiSettings::default_ndi`] (NDI's, with a
    /// slower horizontal outer loop).
    pub ndi: NdiSettings,
    /// Filter settings. Default: [`WindUkfSettings::integrated`] (full measurement set,
    /// the wind rate estimated).
    /// `ukf.dt` must equal `ndi.dt`. The filter starts at the first measurement
    /// ([`WindEstimator`]).
    pub ukf: WindUkfSettings,
    /// Initial estimate of the state components the measurement set does not measure
    /// (with the report's set: position, angles); the measured ones start at the first
    /// measurement. Default: at rest at the origin (S1's start).
    pub x0: State,
    /// Compensate the estimated wind (eq. 6.18-6.20). Default true; false runs NDI on
    /// the estimates alone (to isolate what the compensation buys).
    pub wind_compensation: bool,
}

impl AndiSettings {
    /// ANDI's NDI settings: [`NdiSettings::default`] with the horizontal outer loop
    /// slowed to a triple pole at `w_o = 1.3` rad/s (`kp = 3 w_o^2 = 5.07`,
    /// `kv = 3 w_o = 3.9`, `ki = w_o^3 = 2.197` on x and y; z keeps NDI's 48, 12, 64).
    /// The horizontal gains turn the filter's velocity and wind noise into tilt
    /// commands; the reference's acceleration and attitude motion are fed forward
    /// ([`NdiSettings::attitude_feedforward`]), so tracking does not need the
    /// bandwidth (docs/controllers.md, "ANDI at hover").
    pub fn default_ndi() -> NdiSettings {
        let w: f64 = 1.3;
        let d = NdiSettings::default();
        NdiSettings {
            kp: Vector3::new(3.0 * w * w, 3.0 * w * w, d.kp[2]),
            kv: Vector3::new(3.0 * w, 3.0 * w, d.kv[2]),
            ki: Vector3::new(w * w * w, w * w * w, d.ki[2]),
            ..d
        }
    }
}

impl Default for AndiSettings {
    fn default() -> Self {
        Self {
            ndi: Self::default_ndi(),
            ukf: WindUkfSettings::integrated(),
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
    wind: WindEstimator,
    settings: AndiSettings,
    last_cmd: Input,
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
            wind: WindEstimator::new(WindUkf::new(model, settings.ukf, settings.x0)?),
            settings,
            last_cmd: model.hover_input(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &AndiSettings {
        &self.settings
    }

    /// The filter.
    pub fn filter(&self) -> &WindUkf {
        self.wind.filter()
    }

    /// What the NDI law computed at the last step.
    pub fn last_internals(&self) -> &NdiInternals {
        self.ndi.last_internals()
    }

    /// Hold `position` (m), yaw 0 ([`crate::control::Setpoint::set_hover`]).
    pub fn set_hover(&mut self, position: &Vector3<f64>) -> Result<(), CtrlError> {
        self.ndi.set_hover(position)
    }

    /// Track setpoint rows `[x y z vx vy vz yaw]`
    /// ([`crate::control::Setpoint::set_reference`]).
    pub fn set_reference(&mut self, rows: &[[f64; 7]]) -> Result<(), CtrlError> {
        self.ndi.set_reference(rows)
    }

    /// Steps whose measurement update was skipped (a subset of the fallbacks).
    pub fn skipped_updates(&self) -> u64 {
        self.wind.skipped_updates()
    }
}

impl Controller for Andi {
    fn name(&self) -> &'static str {
        "andi"
    }

    /// Filter `obs.measurement` with `obs.last_input`, then NDI on the estimate with
    /// the wind compensated. Does not read `obs.state`.
    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        self.wind
            .observe(&obs.measurement, &obs.last_input, &self.last_cmd);
        let (wind, wind_rate) = if self.settings.wind_compensation {
            (self.wind.wind(), self.wind.filter().wind_rate())
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let u = self
            .ndi
            .command_with_wind_rate(t, &self.wind.state(), &wind, &wind_rate)?;
        self.last_cmd = u;
        Ok(u)
    }

    /// Integrators cleared, filter back to its first-measurement start, counters cleared.
    fn reset(&mut self) {
        self.ndi.reset_state();
        self.wind.reset();
        self.last_cmd = self.ndi.model().hover_input();
    }

    fn wind_estimate(&self) -> Option<Vector3<f64>> {
        Some(self.wind.wind())
    }

    fn state_estimate(&self) -> Option<State> {
        Some(self.wind.state())
    }

    fn fallback_count(&self) -> u64 {
        self.wind.fallbacks() + self.ndi.fallback_count()
    }

    /// The envelope state of the estimate the NDI law ran on.
    fn envelope(&self) -> crate::control::EnvelopeState {
        self.ndi.envelope()
    }
}
