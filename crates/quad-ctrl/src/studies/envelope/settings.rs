//! [`EnvelopeSettings`]: the envelope, the recovery criteria and the exclusion rule's
//! time, with their defaults; the scenario of a start.

use super::start::Start;
use crate::error::CtrlError;
use crate::factory::Options;
use crate::sim::{Scenario, WindSpec};
use nalgebra::Vector3;
use quad_dyn::{AnyReference, Hover, Reference};

/// Settings of the study (module documentation), with their defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSettings {
    /// Reference. Default: hover at (0, 0, 10) m.
    pub reference: AnyReference,
    /// Random starts. Default 1000.
    pub starts: usize,
    /// Add the named corners. Default true.
    pub corners: bool,
    /// Seed of the starts and of every run's random sources. Default 0.
    pub seed: u64,
    /// Run length (s). Default 25.
    pub duration: f64,
    /// Window at the end of the run over which the position is compared (s). Default 5.
    pub settle_window: f64,
    /// Largest distance from the nominal run over the window (m). Default 0.3.
    pub tolerance: f64,
    /// Time after the start before the tilt is checked (s). Default 1.
    pub tilt_grace: f64,
    /// Tilt allowed beyond the controller's `max_tilt` after the grace (rad). Default 0.05.
    pub tilt_margin: f64,
    /// Radius of the position-offset ball (m). Default 10.
    pub position_radius: f64,
    /// Radius of the velocity-offset ball (m/s). Default 5.
    pub velocity_radius: f64,
    /// Bound of the roll and pitch offsets (rad). Default 0.6.
    pub max_angle: f64,
    /// Bound of the Euler-rate offsets (rad/s). Default 3.
    pub max_rate: f64,
    /// Start times are drawn in `[0, t0_max)` (s). Default 100.
    pub t0_max: f64,
    /// The disturbance. Default: S1's gust.
    pub wind: WindSpec,
    /// Rotor lag of the plant (s). Default 0.
    pub motor_tau: f64,
    /// Time within which the exclusion rule asks a start to be recoverable (s). Default 15.
    pub exclusion_time: f64,
    /// Controller options ([`crate::factory`]).
    pub options: Options,
}

impl Default for EnvelopeSettings {
    fn default() -> Self {
        Self {
            reference: AnyReference::Hover(Hover {
                pos: Vector3::new(0.0, 0.0, 10.0),
                yaw: 0.0,
            }),
            starts: 1000,
            corners: true,
            seed: 0,
            duration: 25.0,
            settle_window: 5.0,
            tolerance: 0.3,
            tilt_grace: 1.0,
            tilt_margin: 0.05,
            position_radius: 10.0,
            velocity_radius: 5.0,
            max_angle: 0.6,
            max_rate: 3.0,
            t0_max: 100.0,
            wind: WindSpec::Sine,
            motor_tau: 0.0,
            exclusion_time: 15.0,
            options: Options::new(),
        }
    }
}

/// Largest number of random starts of one study.
pub const MAX_STARTS: usize = 1_000_000;

impl EnvelopeSettings {
    /// Check every setting.
    pub fn validate(&self) -> Result<(), CtrlError> {
        let bad = |name, reason| Err(CtrlError::InvalidSetting { name, reason });
        if self.starts > MAX_STARTS {
            return bad("starts", "must be <= 1000000");
        }
        if self.starts == 0 && !self.corners {
            return bad("starts", "no start at all: starts = 0 and no corners");
        }
        for (name, v) in [
            ("duration", self.duration),
            ("settle_window", self.settle_window),
            ("tolerance", self.tolerance),
            ("exclusion_time", self.exclusion_time),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, "must be finite and > 0");
            }
        }
        for (name, v) in [
            ("tilt_grace", self.tilt_grace),
            ("tilt_margin", self.tilt_margin),
            ("position_radius", self.position_radius),
            ("velocity_radius", self.velocity_radius),
            ("max_angle", self.max_angle),
            ("max_rate", self.max_rate),
            ("t0_max", self.t0_max),
            ("motor_tau", self.motor_tau),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, "must be finite and >= 0");
            }
        }
        if self.settle_window >= self.duration || self.tilt_grace >= self.duration {
            return bad(
                "settle_window",
                "settle_window and tilt_grace must be shorter than the duration",
            );
        }
        if self.max_angle >= 1.5 {
            return bad("max_angle", "must be < 1.5 rad (the Euler singularity)");
        }
        Ok(())
    }

    /// The scenario of a start: S1's plant, sensors and timing with this study's
    /// reference, wind, rotor lag, duration and seed.
    pub fn scenario(&self, start: &Start) -> Scenario {
        Scenario {
            reference: self.reference,
            wind: self.wind,
            motor_tau: self.motor_tau,
            duration: self.duration,
            seed: self.seed,
            t0: start.t0,
            x0: start.x0,
            ..Scenario::s1()
        }
    }

    /// The nominal start for `start`: the same `t0`, on the reference.
    pub fn nominal(&self, start: &Start) -> Start {
        Start {
            kind: start.kind,
            t0: start.t0,
            x0: self.reference.sample(start.t0).state(),
        }
    }
}
