//! # quad-ffi: the C ABI of quadrs
//!
//! `libquadrs.a` / `libquadrs.so` and the header `include/quadrs.h` (generated from this
//! crate by cbindgen, `crates/quad-ffi/cbindgen.toml`): the MPC, NDI, ANDI, the wind UKF
//! and the model, for flight stacks written in C and C++. The guide, with units, error
//! codes, versioning and thread-safety, is `docs/ffi.md`.
//!
//! Every function here is a thin wrapper of the Rust API of `quad-ctrl` / `quad-dyn`:
//! `quadrs_mpc_step(m, t, x, u)` returns the command of `Mpc::control(t, x)` bit for bit
//! (`tests/abi_bit_identity.rs`).
//!
//! # The contract at the boundary
//! * Return codes ([`QuadrsCode`]): 0 ok; negative: an error, no output written, the
//!   object unchanged where documented; positive: a warning with a valid, finite output
//!   (a fallback was applied, a deadline was hit). [`quadrs_strerror`] names a code,
//!   [`quadrs_last_error`] gives the message of the last non-zero return on this thread
//!   (naming the setting or argument).
//! * `*_new` writes the new object to `*out`, or NULL on any error.
//! * No panic crosses the ABI: every entry point runs under `catch_unwind` as a last-line
//!   guard (no panicking path is known); an object whose call panicked is poisoned and
//!   answers [`QuadrsCode::ErrPoisoned`] from then on.
//! * No heap allocation after `*_new`, except inside the MPC's Clarabel solve (a small
//!   constant number per call; counted in `tests/abi_allocations.rs`).
//! * One object per thread at a time: an object may move between threads, but must not be
//!   used by two threads at once. Different objects are independent.
//!
//! # Unsafe code
//! The workspace denies `unsafe_code`; this crate alone allows it, because a C ABI
//! takes raw pointers. Every pointer is checked for NULL, read and written unaligned by
//! value (so an output may alias an input), and every `unsafe` block carries a `SAFETY`
//! comment stating the caller's obligation it relies on (documented in the header).
#![allow(unsafe_code)]

mod error;
pub mod model;
pub mod mpc;
pub mod ndi;
pub mod ukf;

pub use error::{quadrs_last_error, quadrs_strerror, QuadrsCode};
pub use model::{
    quadrs_dynamics, quadrs_hover_input, quadrs_params_default, quadrs_reference_figure8,
    quadrs_rk4_step, QuadrsParams,
};
pub use mpc::{
    quadrs_mpc_free, quadrs_mpc_info, quadrs_mpc_new, quadrs_mpc_reset, quadrs_mpc_set_hover,
    quadrs_mpc_set_reference, quadrs_mpc_settings_default, quadrs_mpc_step, QuadrsMpc,
    QuadrsMpcInfo, QuadrsMpcSettings, QuadrsMpcStatus, QuadrsSolvePath,
};
pub use ndi::{
    quadrs_andi_free, quadrs_andi_new, quadrs_andi_reset, quadrs_andi_set_hover,
    quadrs_andi_set_reference, quadrs_andi_settings_default, quadrs_andi_state, quadrs_andi_step,
    quadrs_ndi_free, quadrs_ndi_new, quadrs_ndi_reset, quadrs_ndi_set_hover,
    quadrs_ndi_set_reference, quadrs_ndi_settings_default, quadrs_ndi_step, QuadrsAndi, QuadrsNdi,
    QuadrsNdiSettings,
};
pub use ukf::{
    quadrs_ukf_covariance, quadrs_ukf_free, quadrs_ukf_new, quadrs_ukf_predict, quadrs_ukf_reset,
    quadrs_ukf_settings_default, quadrs_ukf_state, quadrs_ukf_update, QuadrsBlockSigmas,
    QuadrsMeasurement, QuadrsSensorNoise, QuadrsUkf, QuadrsUkfSettings, QuadrsWindModel,
};

use core::ffi::c_uint;

/// Version of this ABI. Incremented on any incompatible change (a removed or changed
/// function or field); additions of functions, return codes and trailing settings
/// fields keep it. Compare it with [`quadrs_abi_version`] at start-up.
pub const QUADRS_ABI_VERSION: u32 = 1;

/// Length of a state vector `[x y z vx vy vz phi theta psi phidot thetadot psidot]`
/// (m, m/s, rad, rad/s; inertial frame, z up).
pub const QUADRS_NX: usize = 12;

/// Length of a command: rotor thrusts `[f1 f2 f3 f4]` (N), rotors front, right, back, left.
pub const QUADRS_NU: usize = 4;

/// Columns of a setpoint row `[x y z vx vy vz yaw]` (m, m/s, rad).
pub const QUADRS_SETPOINT_COLUMNS: usize = 7;

/// Length of the wind UKF's augmented state `[x (12); F_wind (3)]` (its covariance is
/// `QUADRS_NZ x QUADRS_NZ`).
pub const QUADRS_NZ: usize = 15;

/// The ABI version of the linked library, [`QUADRS_ABI_VERSION`] when it matches the
/// header.
#[no_mangle]
pub extern "C" fn quadrs_abi_version() -> c_uint {
    QUADRS_ABI_VERSION
}
