//! Supervision of a run, independent of the controller: it ends the run cleanly when
//! the vehicle is lost, with the reason and the time.
//!
//! Checked after every control period on the true state and the reference:
//!
//! | reason | threshold (defaults, [`MonitorSettings`]) |
//! |---|---|
//! | non-finite state, or more than 10 km from the origin | always |
//! | model undefined | `|cos theta| < 0.02` (pitch within 1.1 deg of +-pi/2, where the Euler-rate map is singular) |
//! | tilt | beyond `DEFAULT_MAX_TILT + 0.3` = 1.45 rad |
//! | angular rate | body rate `|omega|` beyond 15 rad/s |
//! | position error | `|p - p_ref|` beyond 50 m |
//! | diverging | position error above 5 m and larger than one second earlier, over each of the last 5 s |

use crate::control::envelope::{tilt, DEFAULT_MAX_TILT, LOST_TILT_MARGIN};
use crate::error::CtrlError;
use quad_dyn::{euler_rate_matrix, RefPoint, State, StateExt};

/// Why a run was ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LossReason {
    /// The state became NaN or infinite, or left the 10 km box.
    NonFinite,
    /// Pitch reached the Euler-angle singularity (the model is undefined there).
    Singular,
    /// Tilt beyond the monitor's limit.
    Tilt,
    /// Body rate beyond the monitor's limit.
    Rate,
    /// Position error beyond the monitor's limit.
    PositionError,
    /// Position error growing for the monitor's window.
    Diverging,
}

impl LossReason {
    /// Lower-case name (`"non_finite"`, `"singular"`, `"tilt"`, `"rate"`,
    /// `"position_error"`, `"diverging"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::NonFinite => "non_finite",
            Self::Singular => "singular",
            Self::Tilt => "tilt",
            Self::Rate => "rate",
            Self::PositionError => "position_error",
            Self::Diverging => "diverging",
        }
    }
}

/// When and why a run was ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Loss {
    /// Time of the control instant at which the loss was detected (s).
    pub t: f64,
    /// Why.
    pub reason: LossReason,
}

/// Thresholds of the supervision (module table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitorSettings {
    /// Supervise at all (the non-finite / 10 km check always runs). Default true.
    pub enabled: bool,
    /// Tilt beyond which the vehicle is lost (rad). Default 1.45.
    pub max_tilt: f64,
    /// Body rate beyond which the vehicle is lost (rad/s). Default 15.
    pub max_rate: f64,
    /// Position error beyond which the vehicle is lost (m). Default 50.
    pub max_position_error: f64,
    /// Position error above which growth counts as divergence (m). Default 5.
    pub diverging_error: f64,
    /// Seconds of uninterrupted growth that count as divergence (whole seconds). Default 5.
    pub diverging_seconds: usize,
}

impl Default for MonitorSettings {
    fn default() -> Self {
        Self {
            enabled: true,
            max_tilt: DEFAULT_MAX_TILT + LOST_TILT_MARGIN,
            max_rate: 15.0,
            max_position_error: 50.0,
            diverging_error: 5.0,
            diverging_seconds: 5,
        }
    }
}

impl MonitorSettings {
    /// Check every threshold finite and > 0, and a window of 1 to 60 s.
    pub fn validate(&self) -> Result<(), CtrlError> {
        for (name, v) in [
            ("monitor.max_tilt", self.max_tilt),
            ("monitor.max_rate", self.max_rate),
            ("monitor.max_position_error", self.max_position_error),
            ("monitor.diverging_error", self.diverging_error),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CtrlError::InvalidSetting {
                    name,
                    reason: "must be finite and > 0",
                });
            }
        }
        if !(1..=60).contains(&self.diverging_seconds) {
            return Err(CtrlError::InvalidSetting {
                name: "monitor.diverging_seconds",
                reason: "must be in 1..=60 (s)",
            });
        }
        Ok(())
    }
}

/// Longest divergence window, the size of the monitor's error history.
const MAX_WINDOW: usize = 61;

/// The run's supervisor: checks each control instant, remembers one error per second.
#[derive(Debug, Clone)]
pub struct Monitor {
    settings: MonitorSettings,
    steps_per_second: usize,
    history: [f64; MAX_WINDOW],
    filled: usize,
    step: usize,
}

impl Monitor {
    /// A monitor for a run at `control_rate` (Hz).
    pub fn new(settings: MonitorSettings, control_rate: f64) -> Self {
        Self {
            settings,
            steps_per_second: (control_rate.round() as usize).max(1),
            history: [0.0; MAX_WINDOW],
            filled: 0,
            step: 0,
        }
    }

    /// Check the state `x` against the reference `r` at one control instant.
    pub fn check(&mut self, x: &State, r: &RefPoint) -> Option<LossReason> {
        if !x.iter().all(|v| v.is_finite()) || x.position().norm() > super::DIVERGENCE_RADIUS {
            return Some(LossReason::NonFinite);
        }
        let s = &self.settings;
        if !s.enabled {
            return None;
        }
        if x[7].cos().abs() < 0.02 {
            return Some(LossReason::Singular);
        }
        if tilt(x) > s.max_tilt {
            return Some(LossReason::Tilt);
        }
        let omega = euler_rate_matrix(&x.euler()) * x.euler_rates();
        if omega.norm() > s.max_rate {
            return Some(LossReason::Rate);
        }
        let e = (x.position() - r.pos).norm();
        if e > s.max_position_error {
            return Some(LossReason::PositionError);
        }
        let diverging = if self.step.is_multiple_of(self.steps_per_second) {
            let w = s.diverging_seconds;
            self.history.copy_within(0..MAX_WINDOW - 1, 1);
            self.history[0] = e;
            self.filled = (self.filled + 1).min(MAX_WINDOW);
            self.filled > w
                && e > s.diverging_error
                && (0..w).all(|i| self.history[i] > self.history[i + 1])
        } else {
            false
        };
        self.step += 1;
        diverging.then_some(LossReason::Diverging)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn at(p: Vector3<f64>) -> RefPoint {
        RefPoint {
            pos: p,
            vel: Vector3::zeros(),
            acc: Vector3::zeros(),
            yaw: 0.0,
        }
    }

    #[test]
    fn thresholds() {
        let r = at(Vector3::zeros());
        let mut m = Monitor::new(MonitorSettings::default(), 50.0);
        let mut x = State::zeros();
        assert_eq!(m.check(&x, &r), None);
        x[6] = 1.5;
        assert_eq!(m.check(&x, &r), Some(LossReason::Tilt));
        x[6] = 0.0;
        x[7] = 1.56;
        assert_eq!(m.check(&x, &r), Some(LossReason::Singular));
        x[7] = 0.0;
        x[9] = 16.0;
        assert_eq!(m.check(&x, &r), Some(LossReason::Rate));
        x[9] = 0.0;
        x[0] = 51.0;
        assert_eq!(m.check(&x, &r), Some(LossReason::PositionError));
        x[0] = f64::NAN;
        assert_eq!(m.check(&x, &r), Some(LossReason::NonFinite));
    }

    #[test]
    fn divergence_needs_the_whole_window_of_growth() {
        let r = at(Vector3::zeros());
        let mut m = Monitor::new(MonitorSettings::default(), 2.0);
        let mut x = State::zeros();
        let mut lost_at = None;
        // error 6, 7, 8, ... m, sampled twice per second, growing every second
        for k in 0..40 {
            x[0] = 6.0 + (k / 2) as f64;
            if let Some(reason) = m.check(&x, &r) {
                lost_at = Some((k, reason));
                break;
            }
        }
        // one sample per second: 6 samples (the 5 s window) after t = 5 s, at step 10
        assert_eq!(lost_at, Some((10, LossReason::Diverging)));
        // an error that stops growing is not divergence
        let mut m = Monitor::new(MonitorSettings::default(), 1.0);
        for k in 0..20 {
            x[0] = 6.0 + (k.min(3)) as f64;
            assert_eq!(m.check(&x, &r), None, "step {k}");
        }
    }
}
