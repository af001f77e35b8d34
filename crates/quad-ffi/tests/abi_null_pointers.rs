//! The C ABI refuses every NULL pointer with its name (`QUADRS_CODE_ERR_NULL`), and
//! the `*_free` and `*_default` functions accept NULL.
#![allow(unsafe_code)]

use core::ptr::{null, null_mut};
use quadrs::*;

mod common;
use common::*;

#[test]
fn null_pointers_are_refused_with_their_name() {
    let p = params();
    let s = mpc_settings();
    let x = [0.0; 12];
    let mut u = [7.0; 4];
    let null_code = code(QuadrsCode::ErrNull);
    let mut out: *mut QuadrsMpc = null_mut();
    // SAFETY: every pointer is NULL or valid.
    unsafe {
        assert_eq!(quadrs_mpc_new(null(), &s, &mut out), null_code);
        assert!(last_error().contains("`p`"));
        assert_eq!(quadrs_mpc_new(&p, null(), &mut out), null_code);
        assert_eq!(quadrs_mpc_new(&p, &s, null_mut()), null_code);
        assert!(out.is_null());
        let m = mpc_ok(&s);
        assert_eq!(
            quadrs_mpc_step(null_mut(), 0.0, x.as_ptr(), u.as_mut_ptr()),
            null_code
        );
        assert_eq!(quadrs_mpc_step(m, 0.0, null(), u.as_mut_ptr()), null_code);
        assert_eq!(quadrs_mpc_step(m, 0.0, x.as_ptr(), null_mut()), null_code);
        assert_eq!(u, [7.0; 4]);
        assert_eq!(quadrs_mpc_set_hover(m, null()), null_code);
        assert_eq!(quadrs_mpc_set_hover(null_mut(), x.as_ptr()), null_code);
        assert_eq!(quadrs_mpc_set_reference(m, null(), 1), null_code);
        assert_eq!(quadrs_mpc_info(m, null_mut()), null_code);
        assert_eq!(quadrs_mpc_info(null(), null_mut()), null_code);
        assert_eq!(quadrs_mpc_reset(null_mut()), null_code);
        quadrs_mpc_free(m);
        quadrs_mpc_free(null_mut());
        let w = [0.0; 3];
        let mut dx = [0.0; 12];
        assert_eq!(
            quadrs_dynamics(null(), x.as_ptr(), u.as_ptr(), w.as_ptr(), dx.as_mut_ptr()),
            null_code
        );
        assert_eq!(
            quadrs_dynamics(&p, x.as_ptr(), u.as_ptr(), null(), dx.as_mut_ptr()),
            null_code
        );
        assert_eq!(
            quadrs_rk4_step(&p, x.as_ptr(), null(), w.as_ptr(), 0.001, dx.as_mut_ptr()),
            null_code
        );
        assert_eq!(
            quadrs_rk4_step(&p, x.as_ptr(), u.as_ptr(), w.as_ptr(), 0.001, null_mut()),
            null_code
        );
        assert_eq!(quadrs_hover_input(&p, null_mut()), null_code);
        assert_eq!(quadrs_reference_figure8(0.0, null_mut()), null_code);
        let n = ndi_settings();
        let f = ukf_settings();
        let mut nd = null_mut();
        assert_eq!(quadrs_ndi_new(&p, null(), &mut nd), null_code);
        assert_eq!(
            quadrs_ndi_step(null_mut(), 0.0, x.as_ptr(), u.as_mut_ptr()),
            null_code
        );
        let mut an = null_mut();
        assert_eq!(quadrs_andi_new(&p, &n, null(), &mut an), null_code);
        assert_eq!(quadrs_andi_new(&p, null(), &f, &mut an), null_code);
        assert!(an.is_null());
        assert_eq!(
            quadrs_andi_step(null_mut(), 0.0, x.as_ptr(), u.as_ptr(), u.as_mut_ptr()),
            null_code
        );
        let mut k = null_mut();
        assert_eq!(quadrs_ukf_new(&p, &f, &mut k), OK);
        assert_eq!(quadrs_ukf_predict(k, null()), null_code);
        assert_eq!(quadrs_ukf_update(k, null()), null_code);
        assert_eq!(quadrs_ukf_state(k, dx.as_mut_ptr(), null_mut()), null_code);
        assert_eq!(quadrs_ukf_covariance(k, null_mut()), null_code);
        assert_eq!(quadrs_ukf_reset(k, null()), null_code);
        assert_eq!(quadrs_ukf_predict(null_mut(), u.as_ptr()), null_code);
        quadrs_ukf_free(k);
        quadrs_ukf_free(null_mut());
        quadrs_ndi_free(null_mut());
        quadrs_andi_free(null_mut());
        quadrs_params_default(null_mut());
        quadrs_mpc_settings_default(null_mut());
        quadrs_ndi_settings_default(null_mut());
        quadrs_ukf_settings_default(null_mut());
    }
}
