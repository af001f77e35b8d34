//! Physical parameters (the report's Table 3.1).

use crate::error::DynError;
#[cfg(not(feature = "std"))]
use crate::math::Float as _;

/// Physical parameters of the quadrotor.
///
/// Defaults are the report's Table 3.1 (its inertias are printed in g m^2 and
/// mean 1e-3 kg m^2). Fields are public for convenience; every consumer that
/// builds on them ([`crate::Quadrotor::new`]) calls [`Params::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Mass `m` (kg). Default 0.468.
    pub mass: f64,
    /// Moment arm `l`, centre of mass to rotor axis (m). Default 0.225.
    pub arm: f64,
    /// Principal inertia about body x, `Ix` (kg m^2). Default 4.856e-3.
    pub ix: f64,
    /// Principal inertia about body y, `Iy` (kg m^2). Default 4.865e-3.
    pub iy: f64,
    /// Principal inertia about body z, `Iz` (kg m^2). Default 8.801e-3.
    pub iz: f64,
    /// Thrust coefficient `Kf`, `f = Kf w^2` (N s^2/rad^2). Default 2.980e-3.
    pub kf: f64,
    /// Drag-moment coefficient `Km`, `tau = Km w^2` (N m s^2/rad^2). Default 1.490e-3.
    pub km: f64,
    /// Linear translational drag `A` (N s/m), force `-A v`. Default 0.01.
    pub drag: f64,
    /// Gravitational acceleration `g` (m/s^2). Default 9.81.
    pub g: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            mass: 0.468,
            arm: 0.225,
            ix: 4.856e-3,
            iy: 4.865e-3,
            iz: 8.801e-3,
            kf: 2.980e-3,
            km: 1.490e-3,
            drag: 0.01,
            g: 9.81,
        }
    }
}

impl Params {
    /// Check every field: mass, arm, inertias, `kf` and `g` finite and > 0;
    /// `km` and `drag` finite and >= 0.
    pub fn validate(&self) -> Result<(), DynError> {
        let positive = [
            ("mass", self.mass),
            ("arm", self.arm),
            ("ix", self.ix),
            ("iy", self.iy),
            ("iz", self.iz),
            ("kf", self.kf),
            ("g", self.g),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(DynError::InvalidParam {
                    name,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        for (name, value) in [("km", self.km), ("drag", self.drag)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(DynError::InvalidParam {
                    name,
                    value,
                    reason: "must be finite and >= 0",
                });
            }
        }
        Ok(())
    }

    /// Per-rotor thrust at hover, `m g / 4` (N).
    #[inline]
    pub fn hover_thrust(&self) -> f64 {
        self.mass * self.g / 4.0
    }

    /// Rotor speed at hover (rad/s).
    #[inline]
    pub fn hover_speed(&self) -> f64 {
        self.rotor_speed(self.hover_thrust())
    }

    /// Rotor speed `w = sqrt(f / Kf)` (rad/s) for a thrust `f` (N); negative thrusts map to 0.
    #[inline]
    pub fn rotor_speed(&self, thrust: f64) -> f64 {
        (thrust.max(0.0) / self.kf).sqrt()
    }

    /// Rotor speed in revolutions per minute for a thrust `f` (N).
    #[inline]
    pub fn rotor_rpm(&self, thrust: f64) -> f64 {
        self.rotor_speed(thrust) * 60.0 / (2.0 * core::f64::consts::PI)
    }

    /// Ratio `Km / Kf` (m): yaw moment per newton of rotor thrust.
    #[inline]
    pub fn yaw_ratio(&self) -> f64 {
        self.km / self.kf
    }
}
