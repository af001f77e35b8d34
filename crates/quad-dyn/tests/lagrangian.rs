//! The Lagrangian terms of eq. 2.27-2.29 (`Quadrotor::rotational_terms`)
//! against finite differences of J(eta) and of the kinetic energy, and the
//! model's angular acceleration against them.

use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;
use quad_dyn::{Input, Params, Quadrotor, State};

fn j_of(m: &Quadrotor, eta: &Vector3<f64>) -> Matrix3<f64> {
    m.rotational_terms(eta, &Vector3::zeros()).j
}

proptest! {
    #[test]
    fn lagrangian_terms_match_finite_differences(
        phi in -3.0..3.0f64, theta in -1.3..1.3f64, psi in -3.0..3.0f64,
        rates in prop::array::uniform3(-6.0..6.0f64),
        u in prop::array::uniform4(0.0..3.5f64),
    ) {
        let m = Quadrotor::new(Params::default()).unwrap();
        let eta = Vector3::new(phi, theta, psi);
        let r = Vector3::from_column_slice(&rates);
        let rt = m.rotational_terms(&eta, &r);
        let h = 1e-6;
        // J' eta' = d/dt J(eta(t)) eta' along eta' = r
        let jdot = (j_of(&m, &(eta + r * h)) - j_of(&m, &(eta - r * h))) / (2.0 * h);
        let scale = r.norm_squared().max(1.0) * 1e-2;
        prop_assert!((jdot * r - rt.jdot_etadot).norm() < 1e-7 * scale);
        // dL/deta_k = d/deta_k (1/2 r^T J(eta) r)
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let t = |q: Vector3<f64>| 0.5 * r.dot(&(j_of(&m, &q) * r));
            let d = (t(eta + e) - t(eta - e)) / (2.0 * h);
            prop_assert!((d - rt.dl_deta[k]).abs() < 1e-7 * scale);
        }
        // the model's eta'' solves J eta'' = W^T M_B + dL/deta - J' eta'
        let u = Input::from_column_slice(&u);
        let x = State::from_fn(|i, _| match i { 6 => phi, 7 => theta, 8 => psi, 9..=11 => r[i - 9], _ => 0.0 });
        let etadd = m.derivative(&x, &u, &Vector3::zeros()).fixed_rows::<3>(9).into_owned();
        let w = m.mixer().wrench(&u);
        let rhs = rt.w.transpose() * Vector3::new(w[1], w[2], w[3]) + rt.dl_deta - rt.jdot_etadot;
        let res = rt.j * etadd - rhs;
        prop_assert!(res.norm() < 1e-10 * rhs.norm().max(1e-3), "{:e}", res.norm());
    }
}
