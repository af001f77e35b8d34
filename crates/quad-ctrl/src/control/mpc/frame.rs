//! The frame each step's QP is written in: origin at the reference position (moved
//! toward the vehicle by the governor, [`super::MpcSettings::max_position_error`]),
//! horizontal axes rotated to the vehicle's heading
//! ([`super::MpcSettings::heading_frame`], [`crate::control::heading`]). The hover model
//! at yaw 0 is exact in it at any heading; the rotor thrusts are the same in every frame.

use crate::control::heading::{into_heading, wrap_angle};
use nalgebra::Vector3;
use quad_dyn::State;

/// Origin and heading of a QP.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QpFrame {
    /// Origin of the positions (m, inertial).
    pub origin: Vector3<f64>,
    /// Heading the horizontal axes are rotated to (rad); 0 without the heading frame.
    pub heading: f64,
    /// Whether the axes are rotated (and the yaw written relative to the heading).
    pub rotate: bool,
}

impl QpFrame {
    /// A state (or a reference state) in the frame: position relative to the origin,
    /// horizontal position and velocity rotated by `Rz(-heading)`, yaw relative to the
    /// heading and wrapped to `(-pi, pi]`.
    #[inline]
    pub fn state_in(&self, x: &State) -> State {
        let mut v = *x;
        for i in 0..3 {
            v[i] -= self.origin[i];
        }
        if self.rotate {
            into_heading(&mut v, self.heading);
            v[8] = wrap_angle(x[8] - self.heading);
        }
        v
    }

    /// The inverse of [`QpFrame::state_in`] (the yaw comes back unwrapped around the heading).
    #[inline]
    pub fn state_out(&self, v: &State) -> State {
        let mut x = *v;
        if self.rotate {
            into_heading(&mut x, -self.heading);
            x[8] = v[8] + self.heading;
        }
        for i in 0..3 {
            x[i] += self.origin[i];
        }
        x
    }

    /// An inertial force (N) in the frame's axes.
    #[inline]
    pub fn force_in(&self, f: &Vector3<f64>) -> Vector3<f64> {
        if self.rotate {
            let (s, c) = self.heading.sin_cos();
            Vector3::new(c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2])
        } else {
            *f
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_and_out_are_inverse() {
        let f = QpFrame {
            origin: Vector3::new(1.0, -2.0, 3.0),
            heading: 2.5,
            rotate: true,
        };
        let x = State::from_fn(|i, _| 0.1 * (i as f64 + 1.0));
        let back = f.state_out(&f.state_in(&x));
        assert!((back - x).norm() < 1e-14);
        // the yaw relative to the heading, wrapped
        let mut y = x;
        y[8] = 2.5 + 2.0 * core::f64::consts::PI + 0.1;
        assert!((f.state_in(&y)[8] - 0.1).abs() < 1e-12);
        // the force along the heading reads as +x
        let g = f.force_in(&Vector3::new(2.5f64.cos(), 2.5f64.sin(), 0.0));
        assert!((g - Vector3::x()).norm() < 1e-15);
    }
}
