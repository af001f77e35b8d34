//! Hover-linear moments realized at the real attitude.
//!
//! LQR and the MPC are designed on the hover linearization, where the Euler angles obey
//! `eta'' = I^-1 M_B`: the Euler-rate map is the identity and there are no gyroscopic
//! terms. Far from hover that is wrong (at a pitch of 1.15 rad, `tan theta = -2.2`
//! couples the body yaw rate into the roll rate), and a linear controller riding its
//! tilt limit chatters and loses the vehicle. [`realize_hover_moments`] keeps the
//! controller's intent, the Euler acceleration `eta''_d = I^-1 M` its moments ask for in
//! the hover model, and returns the body moments that give exactly that acceleration at
//! the current attitude and rates ([`quad_dyn::Quadrotor::moment_for_euler_accel`], eq.
//! 2.29 solved for the moment). At hover it is the identity.

use nalgebra::Vector3;
use quad_dyn::{Quadrotor, State, StateExt, Wrench};

/// The wrench `w` (`[T, Mx, My, Mz]`, N and N m) of a hover-linear controller with its
/// moments replaced by those that realize their hover-model Euler acceleration at the
/// attitude and rates of `x`; `w` unchanged where that is non-finite (the Euler
/// singularity).
pub fn realize_hover_moments(model: &Quadrotor, x: &State, w: &Wrench) -> Wrench {
    let i = model.inertia();
    let etadd = Vector3::new(w[1] / i[(0, 0)], w[2] / i[(1, 1)], w[3] / i[(2, 2)]);
    let m = model.moment_for_euler_accel(&x.euler(), &x.euler_rates(), &etadd);
    if m.iter().all(|v| v.is_finite()) {
        Wrench::new(w[0], m[0], m[1], m[2])
    } else {
        *w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_dyn::Params;

    #[test]
    fn identity_at_hover_and_exact_elsewhere() {
        let m = Quadrotor::new(Params::default()).unwrap();
        let w = Wrench::new(4.0, 0.01, -0.02, 0.003);
        assert!((realize_hover_moments(&m, &State::zeros(), &w) - w).norm() < 1e-15);
        let mut x = State::zeros();
        x[6] = 0.4;
        x[7] = -1.1;
        x[9] = 2.0;
        x[11] = -1.0;
        let got = realize_hover_moments(&m, &x, &w);
        let dx = m.derivative(&x, &m.mixer().thrusts(&got), &Vector3::zeros());
        let want = Vector3::new(
            w[1] / m.params().ix,
            w[2] / m.params().iy,
            w[3] / m.params().iz,
        );
        assert!((dx.fixed_rows::<3>(9) - want).norm() < 1e-9);
    }
}
