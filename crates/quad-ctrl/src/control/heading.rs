//! The heading frame: the hover model is the same at every yaw up to a rotation about
//! the vertical, so a controller designed at yaw 0 stays exact at yaw `psi` when it sees
//! the horizontal position and velocity errors rotated into the current heading,
//! `Rz(-psi) e`, and the yaw error wrapped to `(-pi, pi]` (LQR, MPC; NDI inverts at the
//! reference yaw directly).

use quad_dyn::State;

/// Wrap an angle to `(-pi, pi]` (rad).
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let mut r = a % two_pi;
    if r > core::f64::consts::PI {
        r -= two_pi;
    } else if r <= -core::f64::consts::PI {
        r += two_pi;
    }
    r
}

/// Rotate the horizontal position (`x, y`) and velocity (`vx, vy`) components of `v`
/// by `Rz(-psi)`: inertial components into the frame of heading `psi` (rad).
#[inline]
pub fn into_heading(v: &mut State, psi: f64) {
    let (s, c) = psi.sin_cos();
    for i in [0usize, 3] {
        let (a, b) = (v[i], v[i + 1]);
        v[i] = c * a + s * b;
        v[i + 1] = -s * a + c * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_and_rotate() {
        let pi = core::f64::consts::PI;
        assert!((wrap_angle(3.0 * pi) - pi).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
        assert!((wrap_angle(1.5 * pi) + 0.5 * pi).abs() < 1e-12);
        // a vector along the heading reads as +x in the heading frame
        let psi: f64 = 0.7;
        let mut v = State::zeros();
        v[0] = psi.cos();
        v[1] = psi.sin();
        v[3] = -2.0 * psi.sin();
        v[4] = 2.0 * psi.cos();
        into_heading(&mut v, psi);
        assert!((v[0] - 1.0).abs() < 1e-15 && v[1].abs() < 1e-15);
        assert!(v[3].abs() < 1e-15 && (v[4] - 2.0).abs() < 1e-15);
    }
}
