//! Shared helpers of the C ABI tests (`tests/abi_*.rs`): the C ABI called from Rust
//! exactly as C calls it (raw pointers), and the Rust-side plant and comparisons.
//!
//! Every test file includes this module with `mod common;`, and each uses only some of
//! the helpers: `dead_code` is allowed so that the ones a file does not use are no
//! warning there (`cargo clippy --all-targets -- -D warnings`).
#![allow(unsafe_code, dead_code)]

use core::ffi::CStr;
use nalgebra::Vector3;
use quad_dyn::{rk4_step, Input, Quadrotor, State};
use quadrs::*;

pub const OK: i32 = QuadrsCode::Ok as i32;

pub fn code(c: QuadrsCode) -> i32 {
    c as i32
}

/// A constructor refused bad settings: its return code is `QUADRS_ERR_SETTINGS` and the
/// thread's last error names the offending setting `name`.
pub fn assert_settings_error(rc: i32, name: &str) {
    assert_eq!(
        rc,
        code(QuadrsCode::ErrSettings),
        "{name}: {}",
        last_error()
    );
    assert!(last_error().contains(name), "{name}: {}", last_error());
}

pub fn last_error() -> String {
    // SAFETY: quadrs_last_error never returns NULL and the string is NUL-terminated.
    unsafe { CStr::from_ptr(quadrs_last_error()) }
        .to_str()
        .expect("UTF-8")
        .to_owned()
}

pub fn params() -> QuadrsParams {
    let mut p = core::mem::MaybeUninit::<QuadrsParams>::uninit();
    // SAFETY: writes one QuadrsParams.
    unsafe {
        quadrs_params_default(p.as_mut_ptr());
        p.assume_init()
    }
}

pub fn mpc_settings() -> QuadrsMpcSettings {
    let mut s = core::mem::MaybeUninit::<QuadrsMpcSettings>::uninit();
    // SAFETY: writes one QuadrsMpcSettings.
    unsafe {
        quadrs_mpc_settings_default(s.as_mut_ptr());
        s.assume_init()
    }
}

pub fn ndi_settings() -> QuadrsNdiSettings {
    let mut s = core::mem::MaybeUninit::<QuadrsNdiSettings>::uninit();
    // SAFETY: writes one struct.
    unsafe {
        quadrs_ndi_settings_default(s.as_mut_ptr());
        s.assume_init()
    }
}

/// ANDI's defaults (`quadrs_andi_settings_default`).
pub fn andi_settings() -> (QuadrsNdiSettings, QuadrsUkfSettings) {
    let mut n = core::mem::MaybeUninit::<QuadrsNdiSettings>::uninit();
    let mut f = core::mem::MaybeUninit::<QuadrsUkfSettings>::uninit();
    // SAFETY: writes one struct each.
    unsafe {
        quadrs_andi_settings_default(n.as_mut_ptr(), f.as_mut_ptr());
        (n.assume_init(), f.assume_init())
    }
}

pub fn ukf_settings() -> QuadrsUkfSettings {
    let mut s = core::mem::MaybeUninit::<QuadrsUkfSettings>::uninit();
    // SAFETY: writes one struct.
    unsafe {
        quadrs_ukf_settings_default(s.as_mut_ptr());
        s.assume_init()
    }
}

/// `quadrs_mpc_new`, returning the code and the object (NULL on error).
pub fn new_mpc(p: &QuadrsParams, s: &QuadrsMpcSettings) -> (i32, *mut QuadrsMpc) {
    let mut m: *mut QuadrsMpc = core::ptr::dangling_mut::<QuadrsMpc>(); // must be overwritten
                                                                        // SAFETY: valid pointers.
    let rc = unsafe { quadrs_mpc_new(p, s, &mut m) };
    if rc != OK {
        assert!(m.is_null(), "*out must be NULL on error (code {rc})");
    }
    (rc, m)
}

pub fn mpc_ok(s: &QuadrsMpcSettings) -> *mut QuadrsMpc {
    let (rc, m) = new_mpc(&params(), s);
    assert_eq!(rc, OK, "{}", last_error());
    m
}

pub fn step(m: *mut QuadrsMpc, t: f64, x: &State) -> (i32, [f64; 4]) {
    let mut u = [f64::from_bits(0x7ff8_dead_beef_0001); 4];
    // SAFETY: valid pointers.
    let rc = unsafe { quadrs_mpc_step(m, t, x.as_ptr(), u.as_mut_ptr()) };
    (rc, u)
}

pub fn info(m: *mut QuadrsMpc) -> QuadrsMpcInfo {
    let mut i = core::mem::MaybeUninit::<QuadrsMpcInfo>::uninit();
    // SAFETY: valid pointers.
    unsafe {
        assert_eq!(quadrs_mpc_info(m, i.as_mut_ptr()), OK);
        i.assume_init()
    }
}

pub fn bits<const N: usize>(v: &[f64; N]) -> [u64; N] {
    v.map(f64::to_bits)
}

pub fn plant(model: &Quadrotor, x: &State, u: &Input, wind: &Vector3<f64>) -> State {
    let mut x = *x;
    for _ in 0..20 {
        x = rk4_step(model, &x, u, wind, 0.001);
    }
    x
}

/// A deterministic, noisy-looking perturbation (no RNG needed on either side).
pub fn wobble(k: usize, i: usize) -> f64 {
    0.01 * ((k * 12 + i) as f64 * 0.7).sin()
}
