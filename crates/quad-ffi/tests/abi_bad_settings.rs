//! The C ABI refuses every invalid setting and physical parameter at `*_new`, naming
//! it, and writes NULL to `*out`.
#![allow(unsafe_code)]

use core::ptr::null_mut;
use quadrs::*;

mod common;
use common::*;

#[test]
fn every_bad_mpc_setting_is_refused_by_name() {
    type Edit = fn(&mut QuadrsMpcSettings);
    let cases: [(&str, Edit); 23] = [
        ("horizon", |s| s.horizon = 0),
        ("horizon", |s| s.horizon = 10_001),
        ("dt", |s| s.dt = 0.0),
        ("dt", |s| s.dt = f64::NAN),
        ("state_constraints", |s| s.state_constraints = 2),
        ("vz_max", |s| s.vz_max = -1.0),
        ("max_tilt", |s| s.max_tilt = 2.0),
        ("q", |s| s.q[3] = -1.0),
        ("q", |s| s.q[0] = f64::INFINITY),
        ("r", |s| s.r[2] = 0.0),
        ("deadline", |s| s.deadline = -1e-3),
        ("deadline", |s| s.deadline = f64::NAN),
        ("vz_soft", |s| s.vz_soft = -1),
        ("soft_penalty", |s| s.soft_penalty = 0.0),
        ("tilt_constraints", |s| s.tilt_constraints = 7),
        ("rate_constraints", |s| s.rate_constraints = 7),
        ("max_rate", |s| s.max_rate = 0.0),
        ("max_yaw_rate", |s| s.max_yaw_rate = f64::NAN),
        ("envelope_penalty", |s| s.envelope_penalty = -1.0),
        ("max_vertical_speed", |s| s.max_vertical_speed = 1.0),
        ("max_iter", |s| s.max_iter = 0),
        ("tol", |s| s.tol = 1.0),
        ("max_speed_ratio", |s| s.max_speed_ratio = 0.1),
    ];
    let p = params();
    for (name, edit) in cases {
        let mut s = mpc_settings();
        edit(&mut s);
        let (rc, _) = new_mpc(&p, &s);
        assert_settings_error(rc, name);
    }
    let mut s = mpc_settings();
    s.min_speed_ratio = -0.5;
    assert_settings_error(new_mpc(&p, &s).0, "min_speed_ratio");
    let mut s = mpc_settings();
    s.fast_path = 3;
    assert_eq!(new_mpc(&p, &s).0, code(QuadrsCode::ErrSettings));
    s = mpc_settings();
    s.max_position_error = 0.0;
    assert_settings_error(new_mpc(&p, &s).0, "max_position_error");
}

#[test]
fn every_bad_parameter_is_refused_by_name() {
    type Edit = fn(&mut QuadrsParams);
    let cases: [(&str, Edit); 9] = [
        ("mass", |p| p.mass = 0.0),
        ("arm", |p| p.arm = -1.0),
        ("ix", |p| p.ix = f64::NAN),
        ("iy", |p| p.iy = 0.0),
        ("iz", |p| p.iz = f64::INFINITY),
        ("kf", |p| p.kf = 0.0),
        ("km", |p| p.km = -1.0),
        ("drag", |p| p.drag = f64::NAN),
        ("g", |p| p.g = 0.0),
    ];
    let s = mpc_settings();
    let n = ndi_settings();
    let f = ukf_settings();
    for (name, edit) in cases {
        let mut p = params();
        edit(&mut p);
        assert_eq!(new_mpc(&p, &s).0, code(QuadrsCode::ErrParams), "{name}");
        assert!(last_error().contains(name), "{name}: {}", last_error());
        let mut nd = null_mut();
        let mut an = null_mut();
        let mut k = null_mut();
        let x = [0.0; 12];
        let u = [1.0; 4];
        let w = [0.0; 3];
        let mut dx = [0.0; 12];
        // SAFETY: valid pointers.
        unsafe {
            assert_eq!(quadrs_ndi_new(&p, &n, &mut nd), code(QuadrsCode::ErrParams));
            assert_eq!(
                quadrs_andi_new(&p, &n, &f, &mut an),
                code(QuadrsCode::ErrParams)
            );
            assert_eq!(quadrs_ukf_new(&p, &f, &mut k), code(QuadrsCode::ErrParams));
            assert_eq!(
                quadrs_dynamics(&p, x.as_ptr(), u.as_ptr(), w.as_ptr(), dx.as_mut_ptr()),
                code(QuadrsCode::ErrParams)
            );
            assert_eq!(
                quadrs_rk4_step(
                    &p,
                    x.as_ptr(),
                    u.as_ptr(),
                    w.as_ptr(),
                    1e-3,
                    dx.as_mut_ptr()
                ),
                code(QuadrsCode::ErrParams)
            );
        }
        assert!(nd.is_null() && an.is_null() && k.is_null());
        assert_eq!(dx, [0.0; 12]);
    }
}

#[test]
fn bad_ndi_andi_and_ukf_settings_are_refused_by_name() {
    let p = params();
    type EditN = fn(&mut QuadrsNdiSettings);
    let ndi_cases: [(&str, EditN); 8] = [
        ("kp", |s| s.kp[1] = 0.0),
        ("kv", |s| s.kv[0] = f64::NAN),
        ("ki", |s| s.ki[2] = -1.0),
        ("att_kd", |s| s.att_kd[0] = 0.0),
        ("max_tilt", |s| s.max_tilt = 0.0),
        ("min_vertical_force", |s| s.min_vertical_force = 2.0),
        ("dt", |s| s.dt = -0.02),
        ("max_speed_ratio", |s| s.max_speed_ratio = 0.0),
    ];
    for (name, edit) in ndi_cases {
        let mut s = ndi_settings();
        edit(&mut s);
        let mut n = core::ptr::dangling_mut::<QuadrsNdi>();
        // SAFETY: valid pointers.
        let rc = unsafe { quadrs_ndi_new(&p, &s, &mut n) };
        assert_settings_error(rc, name);
        assert!(n.is_null());
    }
    type EditU = fn(&mut QuadrsUkfSettings);
    let ukf_cases: [(&str, EditU); 7] = [
        ("dt", |s| s.dt = 0.0),
        ("substeps", |s| s.substeps = 0),
        ("measurement", |s| s.measurement = 5),
        ("process_noise", |s| s.process_noise.wind = 0.0),
        ("initial_sigma", |s| s.initial_sigma.angle = f64::NAN),
        ("sensor_noise", |s| s.sensor_noise.rate = 0.0),
        ("x0", |s| s.x0[4] = f64::INFINITY),
    ];
    for (name, edit) in ukf_cases {
        let mut s = ukf_settings();
        edit(&mut s);
        let mut k = core::ptr::dangling_mut::<QuadrsUkf>();
        // SAFETY: valid pointers.
        let rc = unsafe { quadrs_ukf_new(&p, &s, &mut k) };
        assert_settings_error(rc, name);
        assert!(k.is_null());
    }
    // ANDI: the filter must predict one control period
    let n = ndi_settings();
    let mut f = ukf_settings();
    f.dt = 0.01;
    let mut a = core::ptr::dangling_mut::<QuadrsAndi>();
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_andi_new(&p, &n, &f, &mut a) };
    assert_settings_error(rc, "ukf.dt");
    assert!(a.is_null());
}
