//! The flight envelope every controller honours, with one meaning of each limit.
//!
//! * **Tilt** is the angle between the body z axis and the vertical,
//!   `tilt = acos(cos phi cos theta)` (a cone, whatever the heading). Every controller
//!   takes `max_tilt` (rad) with the same default [`DEFAULT_MAX_TILT`] and the same valid
//!   range `(0, MAX_TILT_LIMIT]`:
//!   - above `acos(1 / 3.0625) = 1.238` rad the rotors (at most 3.0625 x hover thrust
//!     each, report eq. 4.29) cannot hold altitude, so [`MAX_TILT_LIMIT`] = 1.24 rad;
//!   - S1 as flown needs about 1.02 rad (at t = 65 s: the gust plus the tip of the
//!     lemniscate, docs/controllers.md), so the default sits between: 1.15 rad.
//! * **Rate**: the roll and pitch Euler rates a controller asks for are limited to
//!   `max_rate` (rad/s, default [`DEFAULT_MAX_RATE`]), the yaw rate to `max_yaw_rate`
//!   (default [`DEFAULT_MAX_YAW_RATE`]): in NDI / ANDI's attitude loop, and in the
//!   envelope-safe LQR's yaw error.
//!
//! [`EnvelopeState`] classifies a state against a controller's limits; a stepped
//! controller reports the state it last saw ([`crate::Controller::envelope`]), beside its
//! solver status.

use crate::error::CtrlError;
use quad_dyn::State;

/// Default tilt limit (rad), the same for every controller (module documentation).
pub const DEFAULT_MAX_TILT: f64 = 1.15;
/// Largest accepted tilt limit (rad): the rotors' altitude-holding limit, rounded.
pub const MAX_TILT_LIMIT: f64 = 1.24;
/// Default limit on the commanded roll and pitch rates (rad/s): 8 rad/s = 458 deg/s.
/// Measured on the envelope study (docs/controllers.md): at 5 rad/s NDI's velocity loop,
/// saturated at the tilt limit, falls into a limit cycle behind the rate-limited attitude.
pub const DEFAULT_MAX_RATE: f64 = 8.0;
/// Default limit on the commanded yaw rate (rad/s): 3 rad/s = 172 deg/s. Yaw authority
/// is weak (the rotors' drag torque) and a heading error is never urgent; a yaw loop
/// closing pi rad at the roll/pitch limit spins the vehicle past the supervision's
/// body-rate limit while it tilts to recover.
pub const DEFAULT_MAX_YAW_RATE: f64 = 3.0;
/// How far beyond its tilt limit a vehicle is counted lost (rad): the supervision
/// threshold of [`crate::sim::monitor`] is `DEFAULT_MAX_TILT + LOST_TILT_MARGIN`.
pub const LOST_TILT_MARGIN: f64 = 0.3;

/// The tilt of a state: the angle between body z and the vertical (rad), in `[0, pi]`.
#[inline]
pub fn tilt(x: &State) -> f64 {
    (x[6].cos() * x[7].cos()).clamp(-1.0, 1.0).acos()
}

/// Check a tilt limit: finite, in `(0, MAX_TILT_LIMIT]` (rad).
pub fn validate_max_tilt(v: f64) -> Result<(), CtrlError> {
    if v.is_finite() && v > 0.0 && v <= MAX_TILT_LIMIT {
        Ok(())
    } else {
        Err(CtrlError::InvalidSetting {
            name: "max_tilt",
            reason: "must be in (0, 1.24] rad (above acos(1/3.0625) = 1.238 rad the rotors \
                     cannot hold altitude)",
        })
    }
}

/// Check a rate limit: finite and > 0 (rad/s).
pub fn validate_max_rate(v: f64) -> Result<(), CtrlError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(CtrlError::InvalidSetting {
            name: "max_rate",
            reason: "must be finite and > 0 (rad/s)",
        })
    }
}

/// Where a state is with respect to a controller's envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum EnvelopeState {
    /// No step taken yet.
    #[default]
    NotRun,
    /// Tilt within `max_tilt` and roll/pitch rates within `max_rate`.
    Inside,
    /// Beyond a limit but not lost: the controller is bringing the vehicle back.
    Outside,
    /// Tilt beyond `max_tilt + LOST_TILT_MARGIN`, pitch near the Euler singularity, or a
    /// non-finite state: what the supervision of a run ends it for.
    Lost,
}

impl EnvelopeState {
    /// Classify `x` against `max_tilt` (rad) and `max_rate` (rad/s).
    pub fn of(x: &State, max_tilt: f64, max_rate: f64) -> Self {
        if !x.iter().all(|v| v.is_finite()) || x[7].cos().abs() < 0.02 {
            return Self::Lost;
        }
        let t = tilt(x);
        if t > max_tilt + LOST_TILT_MARGIN {
            Self::Lost
        } else if t > max_tilt || x[9].abs() > max_rate || x[10].abs() > max_rate {
            Self::Outside
        } else {
            Self::Inside
        }
    }

    /// Lower-case name (`"not_run"`, `"inside"`, `"outside"`, `"lost"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::NotRun => "not_run",
            Self::Inside => "inside",
            Self::Outside => "outside",
            Self::Lost => "lost",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tilt_is_the_cone_angle() {
        let mut x = State::zeros();
        x[6] = 0.3;
        assert!((tilt(&x) - 0.3).abs() < 1e-15);
        x[6] = 0.0;
        x[7] = -0.4;
        assert!((tilt(&x) - 0.4).abs() < 1e-15);
        // body z from roll and pitch: R e3 = [cos phi sin theta, -sin phi, cos phi cos theta]
        // (yaw 0); its angle to e3 is acos(cos phi cos theta) whatever the yaw
        x[6] = 0.5;
        x[7] = 0.6;
        x[8] = 2.0;
        let r = quad_dyn::rotation(&nalgebra::Vector3::new(0.5, 0.6, 2.0));
        let bz = r.column(2);
        assert!((tilt(&x) - bz[2].acos()).abs() < 1e-14);
        assert!((MAX_TILT_LIMIT - (1.0f64 / 3.0625).acos()).abs() < 0.002);
    }

    #[test]
    fn classification() {
        let mut x = State::zeros();
        assert_eq!(EnvelopeState::of(&x, 1.0, 5.0), EnvelopeState::Inside);
        x[9] = 6.0;
        assert_eq!(EnvelopeState::of(&x, 1.0, 5.0), EnvelopeState::Outside);
        x[9] = 0.0;
        x[6] = 1.2;
        assert_eq!(EnvelopeState::of(&x, 1.0, 5.0), EnvelopeState::Outside);
        x[6] = 1.31;
        assert_eq!(EnvelopeState::of(&x, 1.0, 5.0), EnvelopeState::Lost);
        x[6] = 0.0;
        x[7] = core::f64::consts::FRAC_PI_2;
        assert_eq!(EnvelopeState::of(&x, 1.0, 5.0), EnvelopeState::Lost);
        x[7] = f64::NAN;
        assert_eq!(EnvelopeState::of(&x, 1.0, 5.0), EnvelopeState::Lost);
        assert!(validate_max_tilt(1.24).is_ok());
        assert!(validate_max_tilt(1.25).is_err());
        assert!(validate_max_tilt(0.0).is_err());
        assert!(validate_max_rate(f64::INFINITY).is_err());
    }
}
