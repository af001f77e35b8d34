//! The C ABI's commands equal the Rust API of quad-ctrl and quad-dyn (the independent
//! side) bit for bit: the MPC, NDI, ANDI, the wind UKF and the model functions; and the
//! MPC's C defaults are Python's `quadrs.Mpc()` defaults.
#![allow(unsafe_code)]

use core::ptr::null_mut;
use nalgebra::Vector3;
use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::estimation::{WindUkf, WindUkfSettings};
use quad_ctrl::{Controller, Observation};
use quad_dyn::{rk4_step, AnyReference, Input, Params, Quadrotor, State};
use quadrs::*;

mod common;
use common::*;

/// The default MPC on its default reference (the figure-8) under the report's gust:
/// the C ABI and `Mpc::control` give the same commands, bit for bit; then a hover point
/// and a setpoint table, set in both.
#[test]
fn mpc_step_equals_rust_mpc_control_bit_for_bit() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let s = mpc_settings();
    let m = mpc_ok(&s);
    let mut r = Mpc::new(model, AnyReference::default(), MpcSettings::default()).unwrap();
    let mut x = State::zeros();
    let mut paths = std::collections::HashSet::new();
    for k in 0..300 {
        let t = k as f64 * 0.02;
        if k == 150 {
            let pos = [1.0, 2.0, 3.0];
            // SAFETY: valid pointers.
            assert_eq!(unsafe { quadrs_mpc_set_hover(m, pos.as_ptr()) }, OK);
            r.set_hover(&Vector3::from(pos)).unwrap();
        }
        if k == 225 {
            let rows: Vec<[f64; 7]> = (0..20)
                .map(|i| [0.1 * i as f64, 0.0, 3.0, 5.0, 0.0, 0.0, 0.01 * i as f64])
                .collect();
            // SAFETY: 20 rows of 7 doubles.
            let rc = unsafe { quadrs_mpc_set_reference(m, rows.as_ptr().cast(), rows.len()) };
            assert_eq!(rc, OK);
            r.set_reference(&rows).unwrap();
        }
        let (rc, u) = step(m, t, &x);
        let ur = r.control(t, &x).unwrap();
        assert_eq!(bits(&u), bits(&ur.into()), "step {k}");
        // a warning exactly when Rust applied a fallback (the jump to the hover point
        // makes a few QPs fail: the fallback is then the same on both sides)
        let solved = r.last_status() == MpcStatus::Solved;
        assert_eq!(rc == OK, solved, "step {k}: {rc} {}", last_error());
        assert!(rc >= 0);
        let i = info(m);
        assert_eq!(i.status, QuadrsMpcStatus::from(r.last_status()) as i32);
        assert_eq!(i.path, QuadrsSolvePath::from(r.last_path()) as i32);
        paths.insert(i.path);
        let gust = Vector3::new(
            5.0 * (2.0 * core::f64::consts::PI * t / 50.0).sin(),
            0.0,
            0.0,
        );
        x = plant(&model, &x, &ur, &gust);
    }
    assert!(
        paths.len() >= 2,
        "the loop should exercise more than one path: {paths:?}"
    );
    // SAFETY: live object.
    unsafe { quadrs_mpc_free(m) };
}

#[test]
fn mpc_with_clarabel_only_and_other_settings_equals_rust() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut s = mpc_settings();
    s.horizon = 20;
    s.fast_path = 0;
    s.state_constraints = 0;
    s.max_tilt = 0.6;
    s.q[2] = 80.0;
    let m = mpc_ok(&s);
    let mut r = Mpc::new(model, AnyReference::default(), s.to_rust().unwrap()).unwrap();
    let mut x = State::zeros();
    for k in 0..40 {
        let t = k as f64 * 0.02;
        let (rc, u) = step(m, t, &x);
        assert_eq!(rc, OK);
        let ur = r.control(t, &x).unwrap();
        assert_eq!(bits(&u), bits(&ur.into()), "step {k}");
        x = plant(&model, &x, &ur, &Vector3::zeros());
    }
    assert_eq!(info(m).clarabel_steps, 40);
    // SAFETY: live object.
    unsafe { quadrs_mpc_free(m) };
}

#[test]
fn ndi_andi_and_ukf_equal_rust_bit_for_bit() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let p = params();
    let n = ndi_settings();
    let f = ukf_settings();
    let (an_n, an_f) = andi_settings();
    let (mut nd, mut an, mut uk) = (null_mut(), null_mut(), null_mut());
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(quadrs_ndi_new(&p, &n, &mut nd), OK);
        assert_eq!(quadrs_andi_new(&p, &an_n, &an_f, &mut an), OK);
        assert_eq!(quadrs_ukf_new(&p, &f, &mut uk), OK);
    }
    let mut rn = Ndi::new(model, AnyReference::default(), NdiSettings::default()).unwrap();
    let mut ra = Andi::new(model, AnyReference::default(), AndiSettings::default()).unwrap();
    let mut ru = WindUkf::new(model, WindUkfSettings::default(), State::zeros()).unwrap();
    let wind = Vector3::new(0.5, -0.3, 0.1);
    let (mut xn, mut xa) = (State::zeros(), State::zeros());
    let mut applied = model.hover_input();
    for k in 0..200 {
        let t = k as f64 * 0.02;
        if k == 100 {
            let pos = [1.0, -1.0, 2.0];
            // SAFETY: valid pointers.
            unsafe {
                assert_eq!(quadrs_ndi_set_hover(nd, pos.as_ptr()), OK);
                assert_eq!(quadrs_andi_set_hover(an, pos.as_ptr()), OK);
            }
            rn.set_hover(&Vector3::from(pos)).unwrap();
            ra.set_hover(&Vector3::from(pos)).unwrap();
        }
        // NDI on the true state
        let mut u = [0.0; 4];
        // SAFETY: valid pointers.
        let rc = unsafe { quadrs_ndi_step(nd, t, xn.as_ptr(), u.as_mut_ptr()) };
        assert!(rc >= 0);
        let ur = rn
            .step(t, &Observation::perfect(xn, Input::zeros()))
            .unwrap();
        assert_eq!(bits(&u), bits(&ur.into()), "ndi step {k}");
        xn = plant(&model, &xn, &ur, &wind);
        // ANDI and the UKF alone on a noisy measurement of the ANDI plant
        let y = State::from_fn(|i, _| xa[i] + wobble(k, i));
        let mut ua = [0.0; 4];
        let app: [f64; 4] = applied.into();
        // SAFETY: valid pointers.
        let rc = unsafe { quadrs_andi_step(an, t, y.as_ptr(), app.as_ptr(), ua.as_mut_ptr()) };
        assert!(rc >= 0);
        let obs = Observation {
            state: y,
            measurement: y,
            last_input: applied,
        };
        let uar = ra.step(t, &obs).unwrap();
        assert_eq!(bits(&ua), bits(&uar.into()), "andi step {k}");
        // SAFETY: valid pointers.
        unsafe {
            if k > 0 {
                assert_eq!(quadrs_ukf_predict(uk, app.as_ptr()), OK);
            }
            assert_eq!(quadrs_ukf_update(uk, y.as_ptr()), OK);
        }
        if k > 0 {
            ru.predict(&applied).unwrap();
        }
        ru.update(&y).unwrap();
        let (mut xe, mut we) = ([0.0; 12], [0.0; 3]);
        // SAFETY: valid pointers.
        unsafe { assert_eq!(quadrs_ukf_state(uk, xe.as_mut_ptr(), we.as_mut_ptr()), OK) };
        assert_eq!(bits(&xe), bits(&ru.state().into()));
        assert_eq!(bits(&we), bits(&ru.wind().into()));
        // SAFETY: valid pointers.
        unsafe { assert_eq!(quadrs_andi_state(an, xe.as_mut_ptr(), we.as_mut_ptr()), OK) };
        assert_eq!(bits(&we), bits(&ra.wind_estimate().unwrap().into()));
        xa = plant(&model, &xa, &uar, &wind);
        applied = uar;
    }
    let mut cov = [0.0; 225];
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(quadrs_ukf_covariance(uk, cov.as_mut_ptr()), OK);
        quadrs_ndi_free(nd);
        quadrs_andi_free(an);
        quadrs_ukf_free(uk);
    }
    assert_eq!(cov.to_vec(), ru.covariance().as_slice().to_vec());
    // the filter converged on the true wind force (an independent check of the loop)
    assert!((ru.wind() - wind).norm() < 0.1, "{}", ru.wind());
}

#[test]
fn model_functions_equal_quad_dyn() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let p = params();
    let x = State::from_fn(|i, _| 0.1 * (i as f64 + 1.0).sin());
    let u = [1.0, 1.2, 0.9, 1.1];
    let w = [0.3, -0.2, 0.1];
    let mut dx = [0.0; 12];
    let mut xn = [0.0; 12];
    let mut uh = [0.0; 4];
    let mut row = [0.0; 7];
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(
            quadrs_dynamics(&p, x.as_ptr(), u.as_ptr(), w.as_ptr(), dx.as_mut_ptr()),
            OK
        );
        assert_eq!(
            quadrs_rk4_step(
                &p,
                x.as_ptr(),
                u.as_ptr(),
                w.as_ptr(),
                1e-3,
                xn.as_mut_ptr()
            ),
            OK
        );
        assert_eq!(quadrs_hover_input(&p, uh.as_mut_ptr()), OK);
        assert_eq!(quadrs_reference_figure8(3.0, row.as_mut_ptr()), OK);
    }
    let (ui, wi) = (Input::from(u), Vector3::from(w));
    assert_eq!(bits(&dx), bits(&model.derivative(&x, &ui, &wi).into()));
    assert_eq!(
        bits(&xn),
        bits(&rk4_step(&model, &x, &ui, &wi, 1e-3).into())
    );
    assert_eq!(bits(&uh), bits(&model.hover_input().into()));
    use quad_dyn::Reference;
    let r = AnyReference::default().sample(3.0);
    assert_eq!(row[..3], *r.pos.as_slice());
    assert_eq!(row[3..6], *r.vel.as_slice());
    // in place: x_next may be x
    let mut xi: [f64; 12] = x.into();
    // SAFETY: x and x_next alias, which the function allows.
    unsafe {
        let px = xi.as_mut_ptr();
        assert_eq!(
            quadrs_rk4_step(&p, px, u.as_ptr(), w.as_ptr(), 1e-3, px),
            OK
        );
    }
    assert_eq!(bits(&xi), bits(&xn));
}

// ---------------------------------------------------------------- Python's defaults

/// Python's `quadrs.Mpc()` builds its settings through the factory with the S1 setup
/// (`Setup::default()`) and options `horizon=50, state_constraints=True`, and its
/// `control(x, t)` is `Controller::step` with `obs.state = x`, i.e. `Mpc::control(t, x)`
/// without the offset-free filter. Those settings are the C defaults, so
/// `quadrs_mpc_step` on default settings equals Python's `Mpc().control(x, t)` too.
#[test]
fn python_mpc_defaults_are_the_c_defaults() {
    use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue, Options, Setup};
    let mut o = Options::new();
    o.insert("horizon", OptValue::Int(50));
    o.insert("state_constraints", OptValue::Bool(true));
    let ControllerSpec::Mpc(py) =
        ControllerSpec::parse(ControllerKind::Mpc, &Setup::default(), o).unwrap()
    else {
        panic!("the factory returns the kind asked for")
    };
    assert_eq!(py, mpc_settings().to_rust().unwrap());
    assert_eq!(Setup::default().params, Params::default());
    // and Controller::step with a perfect observation is Mpc::control
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut a = Mpc::new(model, AnyReference::default(), py).unwrap();
    let mut b = Mpc::new(model, AnyReference::default(), py).unwrap();
    let mut x = State::zeros();
    x[0] = 0.2;
    for k in 0..20 {
        let t = k as f64 * 0.02;
        let ua = a
            .step(t, &Observation::perfect(x, a.last_command()))
            .unwrap();
        let ub = b.control(t, &x).unwrap();
        assert_eq!(bits(&ua.into()), bits(&ub.into()));
    }
}
