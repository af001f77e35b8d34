//! The C ABI called from Rust exactly as C calls it (raw pointers): every return code,
//! the commands bit for bit against the Rust API of quad-ctrl (the independent side),
//! and heap allocations after `*_new` counted by a global allocator wrapper.
#![allow(unsafe_code)]

use core::ffi::CStr;
use core::ptr::{null, null_mut};
use nalgebra::Vector3;
use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus, SolvePath};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::estimation::{WindUkf, WindUkfSettings};
use quad_ctrl::{Controller, Observation};
use quad_dyn::{rk4_step, AnyReference, Input, Params, Quadrotor, State};
use quadrs::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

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

// ---------------------------------------------------------------- helpers

const OK: i32 = QuadrsCode::Ok as i32;

fn code(c: QuadrsCode) -> i32 {
    c as i32
}

fn last_error() -> String {
    // SAFETY: quadrs_last_error never returns NULL and the string is NUL-terminated.
    unsafe { CStr::from_ptr(quadrs_last_error()) }
        .to_str()
        .expect("UTF-8")
        .to_owned()
}

fn params() -> QuadrsParams {
    let mut p = core::mem::MaybeUninit::<QuadrsParams>::uninit();
    // SAFETY: writes one QuadrsParams.
    unsafe {
        quadrs_params_default(p.as_mut_ptr());
        p.assume_init()
    }
}

fn mpc_settings() -> QuadrsMpcSettings {
    let mut s = core::mem::MaybeUninit::<QuadrsMpcSettings>::uninit();
    // SAFETY: writes one QuadrsMpcSettings.
    unsafe {
        quadrs_mpc_settings_default(s.as_mut_ptr());
        s.assume_init()
    }
}

fn ndi_settings() -> QuadrsNdiSettings {
    let mut s = core::mem::MaybeUninit::<QuadrsNdiSettings>::uninit();
    // SAFETY: writes one struct.
    unsafe {
        quadrs_ndi_settings_default(s.as_mut_ptr());
        s.assume_init()
    }
}

/// ANDI's defaults (`quadrs_andi_settings_default`).
fn andi_settings() -> (QuadrsNdiSettings, QuadrsUkfSettings) {
    let mut n = core::mem::MaybeUninit::<QuadrsNdiSettings>::uninit();
    let mut f = core::mem::MaybeUninit::<QuadrsUkfSettings>::uninit();
    // SAFETY: writes one struct each.
    unsafe {
        quadrs_andi_settings_default(n.as_mut_ptr(), f.as_mut_ptr());
        (n.assume_init(), f.assume_init())
    }
}

fn ukf_settings() -> QuadrsUkfSettings {
    let mut s = core::mem::MaybeUninit::<QuadrsUkfSettings>::uninit();
    // SAFETY: writes one struct.
    unsafe {
        quadrs_ukf_settings_default(s.as_mut_ptr());
        s.assume_init()
    }
}

/// `quadrs_mpc_new`, returning the code and the object (NULL on error).
fn new_mpc(p: &QuadrsParams, s: &QuadrsMpcSettings) -> (i32, *mut QuadrsMpc) {
    let mut m: *mut QuadrsMpc = core::ptr::dangling_mut::<QuadrsMpc>(); // must be overwritten
                                                                        // SAFETY: valid pointers.
    let rc = unsafe { quadrs_mpc_new(p, s, &mut m) };
    if rc != OK {
        assert!(m.is_null(), "*out must be NULL on error (code {rc})");
    }
    (rc, m)
}

fn mpc_ok(s: &QuadrsMpcSettings) -> *mut QuadrsMpc {
    let (rc, m) = new_mpc(&params(), s);
    assert_eq!(rc, OK, "{}", last_error());
    m
}

fn step(m: *mut QuadrsMpc, t: f64, x: &State) -> (i32, [f64; 4]) {
    let mut u = [f64::from_bits(0x7ff8_dead_beef_0001); 4];
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_mpc_step(m, t, x.as_ptr(), u.as_mut_ptr()) };
    (rc, u)
}

fn info(m: *mut QuadrsMpc) -> QuadrsMpcInfo {
    let mut i = core::mem::MaybeUninit::<QuadrsMpcInfo>::uninit();
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(quadrs_mpc_info(m, i.as_mut_ptr()), OK);
        i.assume_init()
    }
}

fn bits<const N: usize>(v: &[f64; N]) -> [u64; N] {
    v.map(f64::to_bits)
}

fn plant(model: &Quadrotor, x: &State, u: &Input, wind: &Vector3<f64>) -> State {
    let mut x = *x;
    for _ in 0..20 {
        x = rk4_step(model, &x, u, wind, 0.001);
    }
    x
}

/// A deterministic, noisy-looking perturbation (no RNG needed on either side).
fn wobble(k: usize, i: usize) -> f64 {
    0.01 * ((k * 12 + i) as f64 * 0.7).sin()
}

// ---------------------------------------------------------------- codes and versioning

#[test]
fn every_code_has_its_own_static_message() {
    let mut seen = std::collections::HashSet::new();
    for c in QuadrsCode::all() {
        // SAFETY: static NUL-terminated strings.
        let s = unsafe { CStr::from_ptr(quadrs_strerror(c as i32)) }
            .to_str()
            .unwrap();
        assert!(!s.is_empty());
        assert!(seen.insert(s.to_owned()), "duplicate message {s}");
        assert_eq!((c as i32) < 0, s.starts_with("error"), "{c:?}: {s}");
        assert_eq!((c as i32) > 0, s.starts_with("warning"), "{c:?}: {s}");
    }
    // SAFETY: as above.
    let unknown = unsafe { CStr::from_ptr(quadrs_strerror(12345)) };
    assert_eq!(unknown.to_str().unwrap(), "unknown quadrs return code");
    assert_eq!(quadrs_abi_version(), QUADRS_ABI_VERSION);
}

#[test]
fn defaults_are_the_rust_defaults() {
    assert_eq!(Params::from(params()), Params::default());
    let s = mpc_settings();
    assert_eq!(s.struct_size, core::mem::size_of::<QuadrsMpcSettings>());
    assert_eq!(s.deadline, 0.0);
    assert_eq!(s.to_rust().unwrap(), MpcSettings::default());
    assert_eq!(ndi_settings().to_rust().unwrap(), NdiSettings::default());
    let (u, x0) = ukf_settings().to_rust().unwrap();
    assert_eq!(u, WindUkfSettings::default());
    assert_eq!(x0, State::zeros());
    // ANDI's defaults: its own NDI gains and the 18-state filter
    let a = AndiSettings::default();
    let (n, f) = andi_settings();
    assert_eq!(n.to_rust().unwrap(), a.ndi);
    let (u, x0) = f.to_rust().unwrap();
    assert_eq!(u, a.ukf);
    assert_eq!(x0, a.x0);
    assert_ne!(a.ukf, WindUkfSettings::default());
    // the standalone filter refuses the 18-state model by name
    let p = params();
    let mut uk = null_mut();
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_ukf_new(&p, &f, &mut uk) };
    assert_eq!(rc, code(QuadrsCode::ErrSettings), "{}", last_error());
    assert!(last_error().contains("wind_model"), "{}", last_error());
    assert!(uk.is_null());
}

#[test]
fn struct_size_other_than_the_library_s_is_refused() {
    let p = params();
    for size in [0, 8, core::mem::size_of::<QuadrsMpcSettings>() - 8, 4096] {
        let mut s = mpc_settings();
        s.struct_size = size;
        let (rc, _) = new_mpc(&p, &s);
        assert_eq!(rc, code(QuadrsCode::ErrStructSize), "size {size}");
        assert!(last_error().contains("struct_size"), "{}", last_error());
    }
    // a struct whose size field says 8 bytes is read no further than that
    let short: [usize; 1] = [8];
    let mut m = null_mut();
    // SAFETY: the library reads only the first word of a struct whose size is wrong.
    let rc = unsafe { quadrs_mpc_new(&p, short.as_ptr().cast(), &mut m) };
    assert_eq!(rc, code(QuadrsCode::ErrStructSize));
    assert!(m.is_null());
    let mut n = ndi_settings();
    n.struct_size -= 1;
    let mut nd = null_mut();
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_ndi_new(&p, &n, &mut nd) };
    assert_eq!(rc, code(QuadrsCode::ErrStructSize));
    let mut u = ukf_settings();
    u.struct_size += 8;
    let mut f = null_mut();
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_ukf_new(&p, &u, &mut f) };
    assert_eq!(rc, code(QuadrsCode::ErrStructSize));
    assert!(last_error().contains("newer"), "{}", last_error());
}

// ---------------------------------------------------------------- NULL pointers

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

// ---------------------------------------------------------------- bad settings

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
        assert_eq!(
            rc,
            code(QuadrsCode::ErrSettings),
            "{name}: {}",
            last_error()
        );
        assert!(last_error().contains(name), "{name}: {}", last_error());
    }
    let mut s = mpc_settings();
    s.min_speed_ratio = -0.5;
    assert_eq!(new_mpc(&p, &s).0, code(QuadrsCode::ErrSettings));
    assert!(last_error().contains("min_speed_ratio"));
    let mut s = mpc_settings();
    s.fast_path = 3;
    assert_eq!(new_mpc(&p, &s).0, code(QuadrsCode::ErrSettings));
    s = mpc_settings();
    s.max_position_error = 0.0;
    assert_eq!(new_mpc(&p, &s).0, code(QuadrsCode::ErrSettings));
    assert!(last_error().contains("max_position_error"));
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
        assert_eq!(rc, code(QuadrsCode::ErrSettings), "{name}");
        assert!(last_error().contains(name), "{name}: {}", last_error());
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
        assert_eq!(
            rc,
            code(QuadrsCode::ErrSettings),
            "{name}: {}",
            last_error()
        );
        assert!(last_error().contains(name), "{name}: {}", last_error());
        assert!(k.is_null());
    }
    // ANDI: the filter must predict one control period
    let n = ndi_settings();
    let mut f = ukf_settings();
    f.dt = 0.01;
    let mut a = core::ptr::dangling_mut::<QuadrsAndi>();
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_andi_new(&p, &n, &f, &mut a) };
    assert_eq!(rc, code(QuadrsCode::ErrSettings));
    assert!(last_error().contains("ukf.dt"), "{}", last_error());
    assert!(a.is_null());
}

// ---------------------------------------------------------------- run-time errors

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

// ---------------------------------------------------------------- bit identity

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

// ---------------------------------------------------------------- allocations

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

/// Objects are `Send`: one per thread, run in parallel, same commands as serially.
#[test]
fn objects_on_different_threads_are_independent() {
    let serial: Vec<u64> = {
        let m = mpc_ok(&mpc_settings());
        let out = (0..20)
            .map(|k| step(m, k as f64 * 0.02, &State::zeros()).1[0].to_bits())
            .collect();
        // SAFETY: live object.
        unsafe { quadrs_mpc_free(m) };
        out
    };
    let handles: Vec<_> = (0..2)
        .map(|_| {
            std::thread::spawn(|| {
                let m = mpc_ok(&mpc_settings());
                let out: Vec<u64> = (0..20)
                    .map(|k| step(m, k as f64 * 0.02, &State::zeros()).1[0].to_bits())
                    .collect();
                // SAFETY: live object, used by this thread only.
                unsafe { quadrs_mpc_free(m) };
                out
            })
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), serial);
    }
    // last-error messages are per thread
    let mut s = mpc_settings();
    s.horizon = 0;
    assert_eq!(new_mpc(&params(), &s).0, code(QuadrsCode::ErrSettings));
    let other = std::thread::spawn(last_error).join().unwrap();
    assert_eq!(other, "");
    assert!(last_error().contains("horizon"));
}

#[test]
fn solve_path_codes_match_the_rust_paths() {
    for (p, c) in [
        (SolvePath::None, QuadrsSolvePath::None),
        (SolvePath::Unconstrained, QuadrsSolvePath::Unconstrained),
        (SolvePath::ActiveSet, QuadrsSolvePath::ActiveSet),
        (SolvePath::Clarabel, QuadrsSolvePath::Clarabel),
        (SolvePath::InteriorPoint, QuadrsSolvePath::InteriorPoint),
    ] {
        assert_eq!(QuadrsSolvePath::from(p), c);
    }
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

// ---------------------------------------------------------------- fuzz

/// A small seeded generator (no dependency): xorshift64*.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[(self.next() % v.len() as u64) as usize]
    }
    /// A value from the edge cases, or a default scaled, or a uniform one.
    fn float(&mut self, default: f64) -> f64 {
        const EDGE: [f64; 12] = [
            0.0,
            -0.0,
            -1.0,
            1e-300,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0,
            0.5,
        ];
        match self.next() % 4 {
            0 => self.pick(&EDGE),
            1 => default * (1.0 + (self.next() % 100) as f64 / 100.0),
            _ => default,
        }
    }
}

/// Every field of every settings struct, and states, times, setpoints: drawn from edge
/// cases (NaN, infinities, 0, huge) around the defaults. Whatever the input: no panic
/// (no `ErrPanic`), every code documented, `*out` NULL on error, and a finite command
/// whenever the code is >= 0.
#[test]
fn fuzzed_inputs_give_documented_codes_and_finite_commands() {
    let documented: Vec<i32> = QuadrsCode::all().iter().map(|c| *c as i32).collect();
    let mut g = Gen(0x9e37_79b9_7f4a_7c15);
    let mut built = 0;
    for case in 0..100 {
        let mut p = params();
        if g.next().is_multiple_of(8) {
            match g.next() % 3 {
                0 => p.mass = g.float(p.mass),
                1 => p.ix = g.float(p.ix),
                _ => p.km = g.float(p.km),
            }
        }
        let mut s = mpc_settings();
        if g.next().is_multiple_of(6) {
            s.horizon = g.pick(&[0, 1, 2, 5, 20, 10_001, usize::MAX]);
        }
        if g.next().is_multiple_of(6) {
            s.dt = g.float(s.dt);
        }
        if g.next().is_multiple_of(6) {
            s.state_constraints = g.pick(&[0, 1, 1, 2, -1]);
        }
        if g.next().is_multiple_of(6) {
            s.vz_max = g.float(s.vz_max);
        }
        if g.next().is_multiple_of(6) {
            s.max_tilt = g.float(s.max_tilt);
        }
        let i = (g.next() % 12) as usize;
        if g.next().is_multiple_of(6) {
            s.q[i] = g.float(s.q[i]);
        }
        let j = (g.next() % 4) as usize;
        if g.next().is_multiple_of(6) {
            s.r[j] = g.float(s.r[j]);
        }
        if g.next().is_multiple_of(6) {
            s.deadline = g.pick(&[0.0, 0.0, 1e-9, 1e-3, -1.0, f64::NAN, f64::INFINITY]);
        }
        if g.next().is_multiple_of(6) {
            s.vz_soft = g.pick(&[0, 1, 1, 3]);
        }
        if g.next().is_multiple_of(6) {
            s.fast_path = g.pick(&[0, 1, 1, 1]);
        }
        if g.next().is_multiple_of(6) {
            s.max_iter = g.pick(&[0, 1, 5, 100, u32::MAX]);
        }
        if g.next().is_multiple_of(6) {
            s.tol = g.float(s.tol);
        }
        if g.next().is_multiple_of(6) {
            s.max_speed_ratio = g.float(s.max_speed_ratio);
        }
        if g.next().is_multiple_of(6) {
            s.max_position_error = g.float(s.max_position_error);
        }
        let (rc, m) = new_mpc(&p, &s);
        assert!(documented.contains(&rc), "case {case}: code {rc}");
        assert_ne!(rc, code(QuadrsCode::ErrPanic), "case {case}");
        if rc != OK {
            assert!(!last_error().is_empty());
            continue;
        }
        built += 1;
        for k in 0..8 {
            let mut x = State::zeros();
            for v in x.iter_mut() {
                *v = if g.next().is_multiple_of(3) {
                    g.float(0.3)
                } else {
                    0.0
                };
            }
            let t = if g.next().is_multiple_of(10) {
                g.float(1.0)
            } else {
                k as f64 * 0.02
            };
            if g.next().is_multiple_of(5) {
                let n = (g.next() % 30) as usize;
                let rows: Vec<[f64; 7]> = (0..n.max(1))
                    .map(|_| core::array::from_fn(|_| g.float(1.0)))
                    .collect();
                // SAFETY: `rows` holds n.max(1) >= n rows.
                let rc = unsafe { quadrs_mpc_set_reference(m, rows.as_ptr().cast(), n) };
                assert!(documented.contains(&rc) && rc <= 0, "case {case}: {rc}");
            }
            let (rc, u) = step(m, t, &x);
            assert!(documented.contains(&rc), "case {case}: code {rc}");
            assert_ne!(rc, code(QuadrsCode::ErrPanic), "case {case}");
            if rc >= 0 {
                assert!(u.iter().all(|v| v.is_finite()), "case {case}: {u:?}");
            } else {
                assert_eq!(u[0].to_bits(), 0x7ff8_dead_beef_0001, "untouched");
            }
        }
        // SAFETY: live object.
        unsafe { quadrs_mpc_free(m) };
    }
    assert!(built > 10, "enough valid settings drawn: {built}");
    // NDI, ANDI and the UKF, fuzzed the same way
    for case in 0..100 {
        let p = params();
        let mut n = ndi_settings();
        if g.next().is_multiple_of(6) {
            n.dt = g.float(n.dt);
        }
        if g.next().is_multiple_of(6) {
            n.kp[0] = g.float(n.kp[0]);
        }
        if g.next().is_multiple_of(6) {
            n.att_kd[2] = g.float(n.att_kd[2]);
        }
        if g.next().is_multiple_of(6) {
            n.max_tilt = g.float(n.max_tilt);
        }
        if g.next().is_multiple_of(6) {
            n.accel_filter_hz = g.float(n.accel_filter_hz);
        }
        let mut f = ukf_settings();
        f.dt = n.dt;
        if g.next().is_multiple_of(6) {
            f.substeps = g.pick(&[0, 1, 1, 3]);
        }
        if g.next().is_multiple_of(6) {
            f.measurement = g.pick(&[0, 0, 1, 2]);
        }
        if g.next().is_multiple_of(6) {
            f.process_noise.wind = g.float(f.process_noise.wind);
        }
        if g.next().is_multiple_of(6) {
            f.sensor_noise.position = g.float(f.sensor_noise.position);
        }
        if g.next().is_multiple_of(6) {
            f.x0[1] = g.float(0.0);
        }
        let (mut nd, mut an, mut uk) = (null_mut(), null_mut(), null_mut());
        // SAFETY: valid pointers.
        let rcs = unsafe {
            [
                quadrs_ndi_new(&p, &n, &mut nd),
                quadrs_andi_new(&p, &n, &f, &mut an),
                quadrs_ukf_new(&p, &f, &mut uk),
            ]
        };
        for rc in rcs {
            assert!(documented.contains(&rc) && rc <= 0, "case {case}: {rc}");
        }
        for k in 0..6 {
            let x: [f64; 12] = core::array::from_fn(|_| {
                if g.next().is_multiple_of(3) {
                    g.float(0.2)
                } else {
                    0.0
                }
            });
            let ua: [f64; 4] = core::array::from_fn(|_| g.float(1.1));
            let t = k as f64 * 0.02;
            let mut u = [f64::from_bits(0x7ff8_dead_beef_0001); 4];
            // SAFETY: valid pointers; NULL objects are refused.
            let rcs = unsafe {
                [
                    quadrs_ndi_step(nd, t, x.as_ptr(), u.as_mut_ptr()),
                    quadrs_andi_step(an, t, x.as_ptr(), ua.as_ptr(), u.as_mut_ptr()),
                    quadrs_ukf_predict(uk, ua.as_ptr()),
                    quadrs_ukf_update(uk, x.as_ptr()),
                ]
            };
            for rc in rcs {
                assert!(documented.contains(&rc), "case {case}: {rc}");
                assert_ne!(rc, code(QuadrsCode::ErrPanic));
            }
            if rcs[0] >= 0 || rcs[1] >= 0 {
                assert!(u.iter().all(|v| v.is_finite()), "case {case}: {u:?}");
            }
        }
        // SAFETY: live objects or NULL.
        unsafe {
            quadrs_ndi_free(nd);
            quadrs_andi_free(an);
            quadrs_ukf_free(uk);
        }
    }
}
