//! Rotor layout, the mixer between rotor thrusts and body wrench, and actuator limits.
//!
//! Plus configuration, body axes as in [`crate::state`]:
//!
//! | rotor | position (body) | spin (seen from above) |
//! |---|---|---|
//! | 1 | `(+l, 0)` front | counter-clockwise |
//! | 2 | `(0, -l)` right | clockwise |
//! | 3 | `(-l, 0)` back | counter-clockwise |
//! | 4 | `(0, +l)` left | clockwise |
//!
//! This is the layout that eqs. 2.23, 2.24 and 2.30 of the report imply:
//! `T = f1+f2+f3+f4`, `Mx = l(f4 - f2)`, `My = l(f3 - f1)`,
//! `Mz = (Km/Kf)(-f1 + f2 - f3 + f4)`.

use crate::error::DynError;
use crate::params::Params;
use crate::state::{Input, NU};
use nalgebra::{SMatrix, Vector4};

/// Body wrench `[T, Mx, My, Mz]`: total thrust (N) and body moments (N m).
pub type Wrench = Vector4<f64>;

/// Maps rotor thrusts to the body wrench and back (eq. 2.23, 2.24, 2.30).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    /// `[T, Mx, My, Mz]^T = M u`.
    pub matrix: SMatrix<f64, 4, NU>,
    /// Exact inverse of `matrix` when `km > 0`; with `km = 0` (no yaw
    /// authority) its yaw column is zero, so `thrusts` ignores `Mz`.
    pub inverse: SMatrix<f64, NU, 4>,
}

impl Mixer {
    /// Build the mixer for the given parameters.
    pub fn new(p: &Params) -> Result<Self, DynError> {
        p.validate()?;
        let l = p.arm;
        let c = p.yaw_ratio();
        #[rustfmt::skip]
        let matrix = SMatrix::<f64, 4, 4>::new(
            1.0, 1.0, 1.0, 1.0,
            0.0, -l, 0.0, l,
            -l, 0.0, l, 0.0,
            -c, c, -c, c,
        );
        // Closed-form inverse; with km = 0 the yaw column is undefined, so
        // use zero yaw authority there (the rotor cannot produce yaw moment).
        let iy = if c > 0.0 { 1.0 / (4.0 * c) } else { 0.0 };
        let h = 1.0 / (2.0 * l);
        #[rustfmt::skip]
        let inverse = SMatrix::<f64, 4, 4>::new(
            0.25, 0.0, -h, -iy,
            0.25, -h, 0.0, iy,
            0.25, 0.0, h, -iy,
            0.25, h, 0.0, iy,
        );
        Ok(Self { matrix, inverse })
    }

    /// Body wrench `[T, Mx, My, Mz]` from rotor thrusts `u` (N).
    #[inline]
    pub fn wrench(&self, u: &Input) -> Wrench {
        self.matrix * u
    }

    /// Rotor thrusts (N) that produce the wrench `w` exactly (may be outside the limits).
    #[inline]
    pub fn thrusts(&self, w: &Wrench) -> Input {
        self.inverse * w
    }
}

/// Rotor limits as ratios of the hover rotor speed (the report's eq. 4.29).
///
/// Thrust scales with the square of speed, so the default speed band
/// `[0.25, 1.75] x` hover speed is a thrust band of `[0.0625, 3.0625] x` hover thrust.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotorLimits {
    /// Minimum rotor speed over hover speed (-). Default 0.25.
    pub min_speed_ratio: f64,
    /// Maximum rotor speed over hover speed (-). Default 1.75.
    pub max_speed_ratio: f64,
}

impl Default for RotorLimits {
    fn default() -> Self {
        Self {
            min_speed_ratio: 0.25,
            max_speed_ratio: 1.75,
        }
    }
}

impl RotorLimits {
    /// Check `0 <= min < max`, both finite.
    pub fn validate(&self) -> Result<(), DynError> {
        let (lo, hi) = (self.min_speed_ratio, self.max_speed_ratio);
        if !(lo.is_finite() && lo >= 0.0) {
            return Err(DynError::InvalidArgument {
                name: "min_speed_ratio",
                value: lo,
                reason: "must be finite and >= 0",
            });
        }
        if !(hi.is_finite() && hi > lo) {
            return Err(DynError::InvalidArgument {
                name: "max_speed_ratio",
                value: hi,
                reason: "must be finite and > min_speed_ratio",
            });
        }
        Ok(())
    }

    /// Minimum thrust per rotor (N).
    #[inline]
    pub fn thrust_min(&self, p: &Params) -> f64 {
        self.min_speed_ratio * self.min_speed_ratio * p.hover_thrust()
    }

    /// Maximum thrust per rotor (N).
    #[inline]
    pub fn thrust_max(&self, p: &Params) -> f64 {
        self.max_speed_ratio * self.max_speed_ratio * p.hover_thrust()
    }

    /// Clamp every rotor thrust into `[thrust_min, thrust_max]`; returns the
    /// clamped input and whether any rotor was clamped. NaN entries map to the
    /// hover thrust (and count as clamped), so the result is always finite.
    #[inline]
    pub fn saturate(&self, p: &Params, u: &Input) -> (Input, bool) {
        let lo = self.thrust_min(p);
        let hi = self.thrust_max(p);
        let mut out = *u;
        let mut clamped = false;
        for v in out.iter_mut() {
            if !v.is_finite() {
                *v = p.hover_thrust();
                clamped = true;
            } else if *v < lo {
                *v = lo;
                clamped = true;
            } else if *v > hi {
                *v = hi;
                clamped = true;
            }
        }
        (out, clamped)
    }
}
