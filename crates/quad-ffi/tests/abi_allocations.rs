//! Heap allocations of the C ABI after `*_new`, counted by a global allocator wrapper
//! (this test binary's allocator): none, except inside the MPC's Clarabel solve.
#![allow(unsafe_code)]

use core::ptr::null_mut;
use nalgebra::Vector3;
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_dyn::{AnyReference, Params, Quadrotor, State};
use quadrs::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

mod common;
use common::*;

// ---------------------------------------------------------------- counting allocator

/// The system allocator, counting the allocations of the current thread (the test
/// harness's own threads allocate at any time).
struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

fn bump() {
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards every call to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded contract.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        // SAFETY: forwarded contract.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = ALLOCS.with(|c| c.get());
    let r = f();
    (r, ALLOCS.with(|c| c.get()) - before)
}

/// After `*_new`, no call allocates, except the MPC step on a Clarabel step, which
/// makes exactly as many allocations as `Mpc::control` does in Rust on the same step
/// (Clarabel's own constant per solve).
#[test]
fn no_heap_allocation_after_new_except_inside_clarabel() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let p = params();
    let s = mpc_settings();
    let m = mpc_ok(&s);
    let mut r = Mpc::new(model, AnyReference::default(), MpcSettings::default()).unwrap();
    let mut x = State::zeros();
    let mut clarabel_steps = 0;
    for k in 0..200 {
        let t = k as f64 * 0.02;
        let ((rc, u), n_ffi) = count(|| step(m, t, &x));
        assert_eq!(rc, OK);
        let (ur, n_rust) = count(|| r.control(t, &x).unwrap());
        assert_eq!(bits(&u), bits(&ur.into()));
        assert_eq!(n_ffi, n_rust, "step {k}: the C ABI adds no allocation");
        let (i, n_info) = count(|| info(m));
        assert_eq!(n_info, 0);
        if i.path == QuadrsSolvePath::Clarabel as i32 {
            clarabel_steps += 1;
            assert!(
                n_ffi > 0 && n_ffi < 64,
                "Clarabel's small constant: {n_ffi}"
            );
        } else {
            assert_eq!(n_ffi, 0, "step {k} on the fast path allocates nothing");
        }
        x = plant(&model, &x, &ur, &Vector3::zeros());
    }
    assert_eq!(r.path_counts().clarabel, clarabel_steps);
    // every other call on an existing object, and the error paths
    let pos = [1.0, 2.0, 3.0];
    let rows = vec![[0.5f64; 7]; 30];
    let nan = [f64::NAN; 12];
    let (rc, n) = count(|| {
        let mut rc = Vec::<i32>::with_capacity(0);
        let _ = &mut rc;
        // SAFETY: valid pointers.
        unsafe {
            [
                quadrs_mpc_set_hover(m, pos.as_ptr()),
                quadrs_mpc_set_reference(m, rows.as_ptr().cast(), 30),
                step(m, 0.0, &State::from(nan)).0,
                quadrs_mpc_set_reference(m, rows.as_ptr().cast(), 0),
                quadrs_mpc_reset(m),
            ]
        }
    });
    assert_eq!(n, 0, "{rc:?}");
    let n_settings = ndi_settings();
    let f = ukf_settings();
    let (mut nd, mut an, mut uk) = (null_mut(), null_mut(), null_mut());
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(quadrs_ndi_new(&p, &n_settings, &mut nd), OK);
        assert_eq!(quadrs_andi_new(&p, &n_settings, &f, &mut an), OK);
        assert_eq!(quadrs_ukf_new(&p, &f, &mut uk), OK);
    }
    let mut xs = State::zeros();
    let applied: [f64; 4] = model.hover_input().into();
    for k in 0..50 {
        let t = k as f64 * 0.02;
        let mut u = [0.0; 4];
        let mut xe = [0.0; 12];
        let mut we = [0.0; 3];
        let mut dx = [0.0; 12];
        let w = [0.2, 0.0, 0.0];
        let (_, n) = count(|| {
            // SAFETY: valid pointers.
            unsafe {
                assert!(quadrs_ndi_step(nd, t, xs.as_ptr(), u.as_mut_ptr()) >= 0);
                assert!(
                    quadrs_andi_step(an, t, xs.as_ptr(), applied.as_ptr(), u.as_mut_ptr()) >= 0
                );
                assert_eq!(quadrs_andi_state(an, xe.as_mut_ptr(), we.as_mut_ptr()), OK);
                assert_eq!(quadrs_ukf_predict(uk, applied.as_ptr()), OK);
                assert_eq!(quadrs_ukf_update(uk, xs.as_ptr()), OK);
                assert_eq!(quadrs_ukf_state(uk, xe.as_mut_ptr(), we.as_mut_ptr()), OK);
                assert_eq!(
                    quadrs_dynamics(&p, xs.as_ptr(), u.as_ptr(), w.as_ptr(), dx.as_mut_ptr()),
                    OK
                );
                let px = xs.as_mut_ptr();
                assert_eq!(
                    quadrs_rk4_step(&p, px, u.as_ptr(), w.as_ptr(), 1e-3, px),
                    OK
                );
                assert_eq!(quadrs_ndi_set_hover(nd, pos.as_ptr()), OK);
                assert_eq!(quadrs_andi_set_reference(an, rows.as_ptr().cast(), 30), OK);
                assert_eq!(
                    quadrs_ndi_step(nd, t, nan.as_ptr(), u.as_mut_ptr()),
                    code(QuadrsCode::ErrNonFinite)
                );
                assert_eq!(
                    quadrs_ukf_update(uk, nan.as_ptr()),
                    code(QuadrsCode::ErrNonFinite)
                );
                let _ = quadrs_strerror(-5);
                let _ = quadrs_last_error();
            }
        });
        assert_eq!(n, 0, "step {k}");
    }
    // SAFETY: live objects, freed once.
    unsafe {
        quadrs_mpc_free(m);
        quadrs_ndi_free(nd);
        quadrs_andi_free(an);
        quadrs_ukf_free(uk);
    }
}
