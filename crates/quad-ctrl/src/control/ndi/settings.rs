//! Tuning and limits of [`super::Ndi`] (`NdiSettings`), their defaults and their validation.

#[cfg(doc)]
use super::Ndi;
use crate::control::envelope::{
    validate_max_rate, validate_max_tilt, DEFAULT_MAX_RATE, DEFAULT_MAX_TILT, DEFAULT_MAX_YAW_RATE,
};
use crate::error::CtrlError;
use nalgebra::Vector3;
use quad_dyn::RotorLimits;

/// Tuning and limits of [`Ndi`]. Defaults are the tuned S1 values (`docs/controllers.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdiSettings {
    /// Position gain `Kp` per axis x, y, z (1/s^2). Default 48 (= 3 w^2, w = 4 rad/s).
    pub kp: Vector3<f64>,
    /// Velocity gain `Kv` per axis (1/s). Default 12 (= 3 w).
    pub kv: Vector3<f64>,
    /// Position integral gain `Ki` per axis (1/s^3). Default 64 (= w^3): with `Kp`, `Kv` a
    /// triple closed-loop pole at `-w = -4` rad/s per axis.
    pub ki: Vector3<f64>,
    /// Limit of the outer integral action `|Ki int e|` per axis (m/s^2). Default 20.
    pub integral_limit: f64,
    /// Largest position-correction speed `|(Kp / Kv) e_p|` per axis (m/s). Default 2.
    /// The outer law is written `Kv (v* + sat((Kp / Kv) e_p) - v)`, identical to
    /// eq. 5.9-5.11 while `|e_p| < max_correction_speed Kv / Kp` (0.5 m with the default
    /// gains), so large position errors are closed at bounded speed instead of by a
    /// saturated high-gain PD (which overshoots).
    pub max_correction_speed: f64,
    /// Attitude proportional gain per angle phi, theta, psi (1/s^2). Default (400, 400, 100):
    /// `w_i^2` with `w_i` = 20 rad/s on roll/pitch, 10 rad/s on yaw.
    pub att_kp: Vector3<f64>,
    /// Attitude rate gain per angle (1/s). Default (40, 40, 20): `2 w_i` (damping 1).
    pub att_kd: Vector3<f64>,
    /// Attitude integral gain per angle (1/s^3). Default (200, 200, 50): a slow integrator
    /// (pole near -0.5 rad/s) against model mismatch; the exact inversion itself leaves no bias.
    pub att_ki: Vector3<f64>,
    /// Limit of the inner integral action `|Ki_a int e|` per angle (rad/s^2). Default 20.
    pub att_integral_limit: f64,
    /// Largest tilt of the commanded thrust vector from vertical (rad), in
    /// `(0, 1.24]`. Default [`DEFAULT_MAX_TILT`] = 1.15 ([`crate::control::envelope`]).
    pub max_tilt: f64,
    /// Largest roll and pitch rate the attitude loop asks for (rad/s), finite and > 0.
    /// Default [`DEFAULT_MAX_RATE`] = 8.
    pub max_rate: f64,
    /// Largest yaw rate the attitude loop asks for (rad/s), finite and > 0. Default
    /// [`DEFAULT_MAX_YAW_RATE`] = 3.
    pub max_yaw_rate: f64,
    /// Cutoff of a first-order low-pass on the outer loop's feedback acceleration (Hz);
    /// 0 turns it off. Default 0 (NDI on the true state needs none; ANDI's default sets
    /// one against the estimate's noise, docs/controllers.md).
    pub accel_filter_hz: f64,
    /// Feed the reference's attitude motion forward into the inner loop (default true):
    /// the attitude `eta_ff(t)` that the reference's own force
    /// `m (acc* + g e3) + A v* - F_w_est` asks for is differentiated (central
    /// differences over one control period) and its rate is added to the rate command,
    /// its acceleration to the pseudo-control, so the attitude follows the reference's
    /// manoeuvre without the inner loop's lag (`2 / w_i` = 0.1 s with the default gains).
    /// Zero at a hover point; off on a step whose command was tilt-limited.
    pub attitude_feedforward: bool,
    /// Smallest vertical component of the commanded force, as a fraction of `m g`, in (0, 1]. Default 0.1.
    pub min_vertical_force: f64,
    /// Rotor limits the allocation respects. Default: [`RotorLimits::default`] (S1's plant limits).
    pub limits: RotorLimits,
    /// Control period (s), the integrators' step. Default 0.02 (50 Hz).
    pub dt: f64,
}

impl Default for NdiSettings {
    fn default() -> Self {
        Self {
            kp: Vector3::repeat(48.0),
            kv: Vector3::repeat(12.0),
            ki: Vector3::repeat(64.0),
            integral_limit: 20.0,
            max_correction_speed: 2.0,
            att_kp: Vector3::new(400.0, 400.0, 100.0),
            att_kd: Vector3::new(40.0, 40.0, 20.0),
            att_ki: Vector3::new(200.0, 200.0, 50.0),
            att_integral_limit: 20.0,
            max_tilt: DEFAULT_MAX_TILT,
            max_rate: DEFAULT_MAX_RATE,
            max_yaw_rate: DEFAULT_MAX_YAW_RATE,
            accel_filter_hz: 0.0,
            attitude_feedforward: true,
            min_vertical_force: 0.1,
            limits: RotorLimits::default(),
            dt: 0.02,
        }
    }
}

fn invalid(name: &'static str, reason: &'static str) -> CtrlError {
    CtrlError::InvalidSetting { name, reason }
}

fn nonneg3(name: &'static str, v: &Vector3<f64>) -> Result<(), CtrlError> {
    if v.iter().all(|g| g.is_finite() && *g >= 0.0) {
        Ok(())
    } else {
        Err(invalid(name, "every entry must be finite and >= 0"))
    }
}

fn pos3(name: &'static str, v: &Vector3<f64>) -> Result<(), CtrlError> {
    if v.iter().all(|g| g.is_finite() && *g > 0.0) {
        Ok(())
    } else {
        Err(invalid(name, "every entry must be finite and > 0"))
    }
}

impl NdiSettings {
    /// Check every setting: `kp, kv, att_kp, att_kd` finite and > 0; `ki, att_ki`
    /// finite and >= 0; integral limits finite and >= 0; `max_tilt` in (0, 1.24];
    /// `max_rate` finite and > 0; `min_vertical_force` in (0, 1]; limits valid; `dt`
    /// finite and > 0.
    pub fn validate(&self) -> Result<(), CtrlError> {
        pos3("kp", &self.kp)?;
        pos3("kv", &self.kv)?;
        nonneg3("ki", &self.ki)?;
        pos3("att_kp", &self.att_kp)?;
        pos3("att_kd", &self.att_kd)?;
        nonneg3("att_ki", &self.att_ki)?;
        for (name, v) in [
            ("integral_limit", self.integral_limit),
            ("max_correction_speed", self.max_correction_speed),
            ("att_integral_limit", self.att_integral_limit),
            ("accel_filter_hz", self.accel_filter_hz),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(name, "must be finite and >= 0"));
            }
        }
        validate_max_tilt(self.max_tilt)?;
        validate_max_rate(self.max_rate)?;
        validate_max_rate(self.max_yaw_rate)
            .map_err(|_| invalid("max_yaw_rate", "must be finite and > 0 (rad/s)"))?;
        if !(self.min_vertical_force > 0.0 && self.min_vertical_force <= 1.0) {
            return Err(invalid("min_vertical_force", "must be in (0, 1]"));
        }
        self.limits.validate()?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid("dt", "must be finite and > 0"));
        }
        Ok(())
    }
}
