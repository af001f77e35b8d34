//! LQR: gain against an independent DARE solve, closed loop on S1, bad input, allocations.

use nalgebra::{DMatrix, SMatrix};
use quad_ctrl::control::lqr::{Lqr, LqrSettings, REPORT_Q, REPORT_R};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_ctrl::{Controller, Observation};
use quad_dyn::{discrete_hover_model, AnyReference, Params, Quadrotor, State};

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

/// Independent DARE: value iteration of the finite-horizon Riccati recursion with
/// dense dynamic matrices and explicit inverses, run to a fixed point.
fn dare_value_iteration(
    ad: &DMatrix<f64>,
    bd: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> DMatrix<f64> {
    let mut p = q.clone();
    for _ in 0..200_000 {
        let s = r + bd.transpose() * &p * bd;
        let k = s.try_inverse().unwrap() * bd.transpose() * &p * ad;
        let next = ad.transpose() * &p * ad - ad.transpose() * &p * bd * &k + q;
        let delta = (&next - &p).norm();
        p = next;
        if delta < 1e-12 * p.norm() {
            break;
        }
    }
    p
}

#[test]
fn gain_matches_independent_dare() {
    let m = model();
    let lqr = Lqr::new(m, AnyReference::default(), LqrSettings::default()).unwrap();
    let (ad, bd) = discrete_hover_model(&m, 0.0, 0.02).unwrap();
    let ad = DMatrix::from_column_slice(12, 12, ad.as_slice());
    let bd = DMatrix::from_column_slice(12, 4, bd.as_slice());
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&REPORT_Q));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&REPORT_R));
    let p = dare_value_iteration(&ad, &bd, &q, &r);
    let k = (&r + bd.transpose() * &p * &bd).try_inverse().unwrap() * bd.transpose() * &p * &ad;
    let k_lqr = DMatrix::from_column_slice(4, 12, lqr.gain().as_slice());
    let rel = (&k - &k_lqr).norm() / k.norm();
    assert!(rel < 1e-7, "relative gain difference {rel}");
    // closed loop is Schur stable: spectral radius < 1 (power iteration on the dense matrix)
    let acl = &ad - &bd * &k;
    let mut v = nalgebra::DVector::from_element(12, 1.0);
    let mut rho = 0.0;
    for _ in 0..2000 {
        let w = &acl * &v;
        rho = w.norm() / v.norm();
        v = w / rho;
    }
    assert!(rho < 1.0, "closed-loop spectral radius {rho}");
    let _ = SMatrix::<f64, 4, 12>::zeros();
}

#[test]
fn s1_beats_report_lqr() {
    let m = model();
    let mut lqr = Lqr::new(m, AnyReference::default(), LqrSettings::default()).unwrap();
    let res = simulate(&mut lqr, &Scenario::s1()).unwrap();
    assert!(!res.diverged);
    let mse = res.metrics.mse;
    // Report Table 4.1 (LQR with saturation): x 6.60, y 4.59, z 7.41 m^2
    assert!(
        mse[0] < 6.60 && mse[1] < 4.59 && mse[2] < 7.41,
        "mse {mse:?}"
    );
    assert_eq!(res.controller_errors, 0);
}

#[test]
fn hover_regulation_from_offset() {
    let m = model();
    let reference = AnyReference::Hover(
        quad_dyn::Hover::new(nalgebra::Vector3::new(0.3, -0.2, 0.5), 0.0).unwrap(),
    );
    let mut lqr = Lqr::new(m, reference, LqrSettings::default()).unwrap();
    let mut sc = Scenario::s1();
    sc.reference = reference;
    sc.wind = quad_ctrl::sim::scenario::WindSpec::None;
    sc.duration = 15.0;
    let res = simulate(&mut lqr, &sc).unwrap();
    let x = res.log.x.last().unwrap();
    assert!((x.fixed_rows::<3>(0) - nalgebra::Vector3::new(0.3, -0.2, 0.5)).norm() < 1e-3);
}

#[test]
fn bad_settings_and_nan_state() {
    let m = model();
    let mut s = LqrSettings::default();
    s.r[0] = 0.0;
    assert!(Lqr::new(m, AnyReference::default(), s).is_err());
    let s = LqrSettings {
        dt: -1.0,
        ..LqrSettings::default()
    };
    assert!(Lqr::new(m, AnyReference::default(), s).is_err());
    let mut s = LqrSettings::default();
    s.q[3] = f64::NAN;
    assert!(Lqr::new(m, AnyReference::default(), s).is_err());
    let mut lqr = Lqr::new(m, AnyReference::default(), LqrSettings::default()).unwrap();
    let mut x = State::zeros();
    x[4] = f64::NAN;
    assert!(lqr
        .step(0.0, &Observation::perfect(x, m.hover_input()))
        .is_err());
    // a huge error saturates to finite limits
    let mut x = State::zeros();
    x[0] = 1e6;
    let u = lqr
        .step(0.0, &Observation::perfect(x, m.hover_input()))
        .unwrap();
    assert!(u.iter().all(|v| v.is_finite()));
    let hover = m.params().hover_thrust();
    assert!(u
        .iter()
        .all(|v| *v >= 0.0625 * hover - 1e-12 && *v <= 3.0625 * hover + 1e-12));
}

#[test]
fn step_is_allocation_free() {
    let m = model();
    let mut lqr = Lqr::new(m, AnyReference::default(), LqrSettings::default()).unwrap();
    let mut x = State::zeros();
    x[0] = 0.3;
    let obs = Observation::perfect(x, m.hover_input());
    let _ = lqr.step(0.0, &obs);
    let before = common::allocs();
    let mut acc = 0.0;
    for k in 0..1000 {
        acc += lqr.step(k as f64 * 0.02, &obs).unwrap()[0];
    }
    let after = common::allocs();
    assert!(acc.is_finite());
    assert_eq!(after - before, 0, "LQR step allocated");
}
