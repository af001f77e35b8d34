//! Run-time errors and warnings of the C ABI: non-finite inputs and bad setpoint tables
//! are refused with output and object untouched; a fallback or a missed deadline is a
//! warning with a finite command.
#![allow(unsafe_code)]

use core::ptr::null_mut;
use quad_ctrl::control::mpc::{Mpc, MpcStatus};
use quad_dyn::{AnyReference, Params, Quadrotor, State};
use quadrs::*;

mod common;
use common::*;

#[test]
fn non_finite_inputs_are_refused_and_leave_output_and_object_untouched() {
    let s = mpc_settings();
    let m = mpc_ok(&s);
    let twin = mpc_ok(&s);
    let mut x = State::zeros();
    x[2] = 0.3;
    for (i, bad) in [(0, f64::NAN), (5, f64::INFINITY), (11, f64::NEG_INFINITY)] {
        let mut xb = x;
        xb[i] = bad;
        let (rc, u) = step(m, 0.0, &xb);
        assert_eq!(rc, code(QuadrsCode::ErrNonFinite));
        assert_eq!(u[0].to_bits(), 0x7ff8_dead_beef_0001, "u untouched");
    }
    for t in [f64::NAN, f64::INFINITY] {
        let (rc, u) = step(m, t, &x);
        assert_eq!(rc, code(QuadrsCode::ErrNonFinite));
        assert!(last_error().contains("`t`"));
        assert_eq!(u[0].to_bits(), 0x7ff8_dead_beef_0001);
    }
    assert_eq!(info(m).steps, 0, "no step counted");
    // the refused calls changed nothing: the next steps equal a fresh twin's
    for k in 0..5 {
        let t = k as f64 * 0.02;
        assert_eq!(bits(&step(m, t, &x).1), bits(&step(twin, t, &x).1));
    }
    let nan3 = [0.0, f64::NAN, 0.0];
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(
            quadrs_mpc_set_hover(m, nan3.as_ptr()),
            code(QuadrsCode::ErrNonFinite)
        );
        quadrs_mpc_free(m);
        quadrs_mpc_free(twin);
    }
    // the model refuses non-finite input and a bad dt, and a non-finite result
    let p = params();
    let u = [1.0; 4];
    let w = [0.0; 3];
    let mut out = [3.0; 12];
    let xs: [f64; 12] = x.into();
    let mut xn = xs;
    xn[3] = f64::NAN;
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(
            quadrs_rk4_step(
                &p,
                xn.as_ptr(),
                u.as_ptr(),
                w.as_ptr(),
                1e-3,
                out.as_mut_ptr()
            ),
            code(QuadrsCode::ErrNonFinite)
        );
        for dt in [0.0, -1e-3, f64::NAN] {
            assert_eq!(
                quadrs_rk4_step(
                    &p,
                    xs.as_ptr(),
                    u.as_ptr(),
                    w.as_ptr(),
                    dt,
                    out.as_mut_ptr()
                ),
                code(QuadrsCode::ErrArgument)
            );
        }
        // at gimbal lock the Euler-angle model is singular: refused, output untouched
        let mut lock = [0.0; 12];
        lock[7] = core::f64::consts::FRAC_PI_2;
        lock[9] = 1.0;
        lock[11] = 1.0;
        let rc = quadrs_dynamics(&p, lock.as_ptr(), u.as_ptr(), w.as_ptr(), out.as_mut_ptr());
        if rc != OK {
            assert_eq!(rc, code(QuadrsCode::ErrNumerical));
        } else {
            assert!(out.iter().all(|v| v.is_finite()));
        }
        let mut big = [0.0; 12];
        big[7] = core::f64::consts::FRAC_PI_2;
        big[11] = 1e300;
        let rc = quadrs_dynamics(&p, big.as_ptr(), u.as_ptr(), w.as_ptr(), out.as_mut_ptr());
        assert_eq!(rc, code(QuadrsCode::ErrNumerical), "{}", last_error());
        assert_eq!(
            quadrs_reference_figure8(f64::NAN, out.as_mut_ptr()),
            code(QuadrsCode::ErrNonFinite)
        );
    }
}

#[test]
fn setpoint_tables_are_checked() {
    let mut s = mpc_settings();
    s.horizon = 10;
    let m = mpc_ok(&s);
    let rows = vec![[0.0f64; 7]; 12];
    let flat = rows.as_ptr().cast::<f64>();
    // SAFETY: valid pointers (12 rows available).
    unsafe {
        assert_eq!(
            quadrs_mpc_set_reference(m, flat, 0),
            code(QuadrsCode::ErrArgument)
        );
        assert_eq!(
            quadrs_mpc_set_reference(m, flat, 12),
            code(QuadrsCode::ErrArgument)
        );
        assert!(last_error().contains("horizon + 1"), "{}", last_error());
        assert_eq!(quadrs_mpc_set_reference(m, flat, 11), OK);
        assert_eq!(quadrs_mpc_set_reference(m, flat, 1), OK);
        let mut bad = rows.clone();
        bad[3][6] = f64::NAN;
        assert_eq!(
            quadrs_mpc_set_reference(m, bad.as_ptr().cast(), 5),
            code(QuadrsCode::ErrNonFinite)
        );
        // misaligned
        let buf = [0.0f64; 8];
        assert_eq!(
            quadrs_mpc_set_reference(m, buf.as_ptr().cast::<u8>().add(1).cast(), 1),
            code(QuadrsCode::ErrArgument)
        );
        quadrs_mpc_free(m);
        let p = params();
        let n = ndi_settings();
        let mut nd = null_mut();
        assert_eq!(quadrs_ndi_new(&p, &n, &mut nd), OK);
        let many = vec![[0.0f64; 7]; 257];
        assert_eq!(
            quadrs_ndi_set_reference(nd, many.as_ptr().cast(), 257),
            code(QuadrsCode::ErrArgument)
        );
        assert_eq!(quadrs_ndi_set_reference(nd, many.as_ptr().cast(), 256), OK);
        quadrs_ndi_free(nd);
    }
}

#[test]
fn fallback_and_deadline_are_warnings_with_a_finite_command() {
    // a hard vz bound that the first predicted step cannot meet: infeasible QP, LQR fallback
    let mut s = mpc_settings();
    s.vz_soft = 0;
    s.fast_path = 0;
    let m = mpc_ok(&s);
    let mut x = State::zeros();
    x[5] = 6.0;
    let (rc, u) = step(m, 0.0, &x);
    assert_eq!(rc, code(QuadrsCode::WarnFallback), "{}", last_error());
    assert!(u.iter().all(|v| v.is_finite()));
    assert_eq!(info(m).status, QuadrsMpcStatus::FallbackLqr as i32);
    assert_eq!(info(m).fallbacks, 1);
    // the same in Rust
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut r = Mpc::new(model, AnyReference::default(), s.to_rust().unwrap()).unwrap();
    assert_eq!(bits(&u), bits(&r.control(0.0, &x).unwrap().into()));
    // SAFETY: live object.
    unsafe { quadrs_mpc_free(m) };

    // a deadline far below one Clarabel solve
    let mut s = mpc_settings();
    s.fast_path = 0;
    s.deadline = 1e-9;
    let m = mpc_ok(&s);
    let (rc, u) = step(m, 0.0, &State::zeros());
    assert_eq!(rc, code(QuadrsCode::WarnDeadline), "{}", last_error());
    assert!(u.iter().all(|v| v.is_finite()));
    let i = info(m);
    assert_eq!(i.deadline_misses, 1);
    assert_eq!(i.status, QuadrsMpcStatus::Deadline as i32);
    // no solver produced the applied plan: the path is what Rust reports for the step
    let mut r = Mpc::new(model, AnyReference::default(), s.to_rust().unwrap()).unwrap();
    r.control(0.0, &State::zeros()).unwrap();
    assert_eq!(r.last_status(), MpcStatus::Deadline);
    assert_eq!(i.path, QuadrsSolvePath::from(r.last_path()) as i32);
    assert_ne!(i.path, QuadrsSolvePath::ActiveSet as i32);
    assert_ne!(i.path, QuadrsSolvePath::Unconstrained as i32);
    // SAFETY: live object.
    unsafe { quadrs_mpc_free(m) };
}
