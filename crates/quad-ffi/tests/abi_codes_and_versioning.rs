//! The C ABI's return codes and versioning: every code's static message, the ABI
//! version, the settings defaults equal to the Rust defaults, `struct_size` checks,
//! and the solve-path codes.
#![allow(unsafe_code)]

use core::ffi::CStr;
use core::ptr::null_mut;
use quad_ctrl::control::andi::AndiSettings;
use quad_ctrl::control::mpc::{MpcSettings, SolvePath};
use quad_ctrl::control::ndi::NdiSettings;
use quad_ctrl::estimation::WindUkfSettings;
use quad_dyn::{Params, State};
use quadrs::*;

mod common;
use common::*;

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
