//! Reference trajectories: the report's figure-8 (lemniscate of Bernoulli) and hover.

use crate::error::{check_finite, check_positive, DynError};
#[cfg(not(feature = "std"))]
use crate::math::Float as _;
use crate::state::{State, IDX_POS, IDX_VEL};
use nalgebra::Vector3;

/// One sample of a reference: position, velocity, acceleration (inertial) and yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefPoint {
    /// Position (m).
    pub pos: Vector3<f64>,
    /// Velocity (m/s).
    pub vel: Vector3<f64>,
    /// Acceleration (m/s^2).
    pub acc: Vector3<f64>,
    /// Yaw angle (rad).
    pub yaw: f64,
}

impl RefPoint {
    /// The reference as a state vector: position, velocity and yaw set, every other
    /// component (roll, pitch, Euler rates) zero. This is the `x_ref` that LQR and the
    /// MPC track and that the closed-loop log records.
    pub fn state(&self) -> State {
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(IDX_POS).copy_from(&self.pos);
        x.fixed_rows_mut::<3>(IDX_VEL).copy_from(&self.vel);
        x[8] = self.yaw;
        x
    }
}

/// A time-parameterized reference. One required method.
pub trait Reference {
    /// Sample the reference at time `t` (s).
    fn sample(&self, t: f64) -> RefPoint;
}

/// The figure-8 of the report's eq. 3.1-3.3, with the ramp applied as a factor.
///
/// ```text
/// s(t) = w t - pi/2,   r(t) = 1 - exp(-t / tau)
/// x = A cos s / (1 + sin^2 s) * r(t)
/// y = A sin s cos s / (1 + sin^2 s) * r(t)
/// z = A r(t)
/// ```
/// The report divides x and y by `r(t)` (unbounded as t -> 0); see `docs/model.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figure8 {
    /// Amplitude `A` (m). Default 20.
    pub amplitude: f64,
    /// Angular rate `w` (rad/s). Default 2 pi / 20.
    pub omega: f64,
    /// Ramp time constant `tau` (s). Default 10.
    pub tau: f64,
}

impl Default for Figure8 {
    fn default() -> Self {
        Self {
            amplitude: 20.0,
            omega: 2.0 * core::f64::consts::PI / 20.0,
            tau: 10.0,
        }
    }
}

/// Value and first two derivatives of `n / d`.
#[inline]
fn quotient(n: [f64; 3], d: [f64; 3]) -> [f64; 3] {
    let q = n[0] / d[0];
    let q1 = (n[1] * d[0] - n[0] * d[1]) / (d[0] * d[0]);
    // (n/d)'' = (n'' - 2 q' d' - q d'') / d
    let q2 = (n[2] - 2.0 * q1 * d[1] - q * d[2]) / d[0];
    [q, q1, q2]
}

impl Figure8 {
    /// Build a figure-8; amplitude and tau must be finite and > 0, omega finite.
    pub fn new(amplitude: f64, omega: f64, tau: f64) -> Result<Self, DynError> {
        check_positive("amplitude", amplitude)?;
        check_positive("tau", tau)?;
        check_finite("omega", &[omega])?;
        Ok(Self {
            amplitude,
            omega,
            tau,
        })
    }
}

impl Reference for Figure8 {
    fn sample(&self, t: f64) -> RefPoint {
        let a = self.amplitude;
        let w = self.omega;
        let s = w * t - core::f64::consts::FRAC_PI_2;
        let (ss, cs) = s.sin_cos();
        let (s2, c2) = (2.0 * s).sin_cos();
        // denominator D = 1 + sin^2 s, D' = sin 2s, D'' = 2 cos 2s (derivatives in s)
        let d = [1.0 + ss * ss, s2, 2.0 * c2];
        let lx = quotient([cs, -ss, -cs], d);
        let ly = quotient([0.5 * s2, c2, -2.0 * s2], d);
        let e = (-t / self.tau).exp();
        let r = [1.0 - e, e / self.tau, -e / (self.tau * self.tau)];
        // p = A L(s(t)) r(t): p' = A (w L' r + L r'), p'' = A (w^2 L'' r + 2 w L' r' + L r'')
        let comp = |l: [f64; 3]| {
            [
                a * l[0] * r[0],
                a * (w * l[1] * r[0] + l[0] * r[1]),
                a * (w * w * l[2] * r[0] + 2.0 * w * l[1] * r[1] + l[0] * r[2]),
            ]
        };
        let x = comp(lx);
        let y = comp(ly);
        RefPoint {
            pos: Vector3::new(x[0], y[0], a * r[0]),
            vel: Vector3::new(x[1], y[1], a * r[1]),
            acc: Vector3::new(x[2], y[2], a * r[2]),
            yaw: 0.0,
        }
    }
}

/// Hold a fixed point with a fixed yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hover {
    /// Position to hold (m).
    pub pos: Vector3<f64>,
    /// Yaw to hold (rad).
    pub yaw: f64,
}

impl Hover {
    /// Hover at `pos` (m) with yaw `yaw` (rad); all finite.
    pub fn new(pos: Vector3<f64>, yaw: f64) -> Result<Self, DynError> {
        check_finite("pos", pos.as_slice())?;
        check_finite("yaw", &[yaw])?;
        Ok(Self { pos, yaw })
    }
}

impl Reference for Hover {
    fn sample(&self, _t: f64) -> RefPoint {
        RefPoint {
            pos: self.pos,
            vel: Vector3::zeros(),
            acc: Vector3::zeros(),
            yaw: self.yaw,
        }
    }
}

/// Either of the built-in references (static dispatch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AnyReference {
    /// The figure-8.
    Figure8(Figure8),
    /// A hover point.
    Hover(Hover),
}

impl Default for AnyReference {
    fn default() -> Self {
        Self::Figure8(Figure8::default())
    }
}

impl Reference for AnyReference {
    #[inline]
    fn sample(&self, t: f64) -> RefPoint {
        match self {
            Self::Figure8(f) => f.sample(t),
            Self::Hover(h) => h.sample(t),
        }
    }
}
