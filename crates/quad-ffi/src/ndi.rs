//! NDI (`quad_ctrl::control::ndi::Ndi`) behind `QuadrsNdi`, and ANDI
//! (`quad_ctrl::control::andi::Andi`, NDI on the wind UKF's estimate) behind `QuadrsAndi`.

use crate::error::{
    clear_out, finite_time, free_handle, guard, opaque, out_ptr, publish, read_array, read_finite,
    read_settings, warn, with_handle, with_handle_ref, write_array, Fail, Handle, QuadrsCode,
};
use crate::model::{read_model, QuadrsParams};
use crate::mpc::rows_view;
use crate::ukf::QuadrsUkfSettings;
use core::ffi::c_int;
use nalgebra::Vector3;
use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::{AnyReference, Input, RotorLimits, State};

/// Settings of NDI (and of ANDI's control law). Start from
/// [`quadrs_ndi_settings_default`] (it sets `struct_size`). Gains per axis x, y, z or per
/// angle phi, theta, psi.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsNdiSettings {
    /// `sizeof(QuadrsNdiSettings)`, set by [`quadrs_ndi_settings_default`].
    pub struct_size: usize,
    /// Control period (s), finite and > 0. Default 0.02.
    pub dt: f64,
    /// Position gain (1/s^2), finite and > 0. Default 48.
    pub kp: [f64; 3],
    /// Velocity gain (1/s), finite and > 0. Default 12.
    pub kv: [f64; 3],
    /// Position integral gain (1/s^3), finite and >= 0. Default 64.
    pub ki: [f64; 3],
    /// Limit of the integral action per axis (m/s^2), finite and >= 0. Default 20.
    pub integral_limit: f64,
    /// Largest position-correction speed per axis (m/s), finite and >= 0. Default 2.
    pub max_correction_speed: f64,
    /// Attitude gain (1/s^2), finite and > 0. Default (400, 400, 100).
    pub att_kp: [f64; 3],
    /// Attitude rate gain (1/s), finite and > 0. Default (40, 40, 20).
    pub att_kd: [f64; 3],
    /// Attitude integral gain (1/s^3), finite and >= 0. Default (200, 200, 50).
    pub att_ki: [f64; 3],
    /// Limit of the attitude integral action (rad/s^2), finite and >= 0. Default 20.
    pub att_integral_limit: f64,
    /// Largest commanded tilt (rad), in (0, 1.24]. Default 1.15.
    pub max_tilt: f64,
    /// Largest roll and pitch rate asked for (rad/s), finite and > 0. Default 8.
    pub max_rate: f64,
    /// Largest yaw rate asked for (rad/s), finite and > 0. Default 3.
    pub max_yaw_rate: f64,
    /// Low-pass cutoff on the outer loop's feedback acceleration (Hz), 0 = off. Default 0.
    pub accel_filter_hz: f64,
    /// Feed the reference's attitude rate and acceleration forward into the attitude
    /// loop (`NdiSettings::attitude_feedforward`): 1 on, 0 off. Default 1.
    pub attitude_feedforward: c_int,
    /// Smallest vertical force as a fraction of `m g`, in (0, 1]. Default 0.1.
    pub min_vertical_force: f64,
    /// Smallest rotor speed over hover speed (-), finite and >= 0. Default 0.25.
    pub min_speed_ratio: f64,
    /// Largest rotor speed over hover speed (-), > `min_speed_ratio`. Default 1.75.
    pub max_speed_ratio: f64,
}

impl QuadrsNdiSettings {
    /// The C view of Rust settings.
    pub fn from_rust(s: &NdiSettings) -> Self {
        Self {
            struct_size: core::mem::size_of::<Self>(),
            dt: s.dt,
            kp: s.kp.into(),
            kv: s.kv.into(),
            ki: s.ki.into(),
            integral_limit: s.integral_limit,
            max_correction_speed: s.max_correction_speed,
            att_kp: s.att_kp.into(),
            att_kd: s.att_kd.into(),
            att_ki: s.att_ki.into(),
            att_integral_limit: s.att_integral_limit,
            max_tilt: s.max_tilt,
            max_rate: s.max_rate,
            max_yaw_rate: s.max_yaw_rate,
            accel_filter_hz: s.accel_filter_hz,
            attitude_feedforward: c_int::from(s.attitude_feedforward),
            min_vertical_force: s.min_vertical_force,
            min_speed_ratio: s.limits.min_speed_ratio,
            max_speed_ratio: s.limits.max_speed_ratio,
        }
    }

    /// The Rust settings (checks the flag; the rest is validated by the constructors).
    pub fn to_rust(&self) -> Result<NdiSettings, CtrlError> {
        Ok(NdiSettings {
            kp: self.kp.into(),
            kv: self.kv.into(),
            ki: self.ki.into(),
            integral_limit: self.integral_limit,
            max_correction_speed: self.max_correction_speed,
            att_kp: self.att_kp.into(),
            att_kd: self.att_kd.into(),
            att_ki: self.att_ki.into(),
            att_integral_limit: self.att_integral_limit,
            max_tilt: self.max_tilt,
            max_rate: self.max_rate,
            max_yaw_rate: self.max_yaw_rate,
            accel_filter_hz: self.accel_filter_hz,
            attitude_feedforward: match self.attitude_feedforward {
                0 => false,
                1 => true,
                _ => {
                    return Err(CtrlError::InvalidSetting {
                        name: "attitude_feedforward",
                        reason: "must be 0 or 1",
                    })
                }
            },
            min_vertical_force: self.min_vertical_force,
            limits: RotorLimits {
                min_speed_ratio: self.min_speed_ratio,
                max_speed_ratio: self.max_speed_ratio,
            },
            dt: self.dt,
        })
    }
}

/// NDI (opaque). Build with [`quadrs_ndi_new`], free with [`quadrs_ndi_free`].
pub struct QuadrsNdi(Handle<Ndi>);
opaque!(QuadrsNdi, Ndi);

/// ANDI: NDI on the wind UKF's estimate with the estimated wind force compensated
/// (opaque). Build with [`quadrs_andi_new`], free with [`quadrs_andi_free`].
pub struct QuadrsAndi(Handle<Andi>);
opaque!(QuadrsAndi, Andi);

/// Write the Rust defaults of NDI (`NdiSettings::default()`, also ANDI's) to `*out`;
/// NULL is a no-op.
///
/// # Safety
/// `out` is NULL or valid for writing one `QuadrsNdiSettings`.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_settings_default(out: *mut QuadrsNdiSettings) {
    if !out.is_null() {
        let s = QuadrsNdiSettings::from_rust(&NdiSettings::default());
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { out.write_unaligned(s) };
    }
}

/// Build NDI for the model `p` with settings `s`, tracking the report's figure-8 until
/// [`quadrs_ndi_set_hover`] or [`quadrs_ndi_set_reference`]. `*out` is the object, or
/// NULL on any error.
///
/// # Safety
/// `p`, `s` NULL or readable (`s->struct_size` set); `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_new(
    p: *const QuadrsParams,
    s: *const QuadrsNdiSettings,
    out: *mut *mut QuadrsNdi,
) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        unsafe { clear_out(out, "out") }?;
        let model = unsafe { read_model(p) }?;
        let s = unsafe { read_settings(s, "s") }?;
        let ndi = Ndi::new(
            model,
            AnyReference::default(),
            s.to_rust().map_err(Fail::setup)?,
        )
        .map_err(Fail::setup)?;
        // SAFETY: `out` checked non-NULL above.
        unsafe { publish(out, ndi) };
        Ok(QuadrsCode::Ok)
    })
}

/// Hold `position[3]` (m) with yaw 0 from the next step on.
///
/// # Safety
/// `n` NULL or a live object from [`quadrs_ndi_new`]; `position` NULL or 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_set_hover(n: *mut QuadrsNdi, position: *const f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(n, "n", |ndi| {
            let pos = Vector3::from(read_finite::<3>(position, "position")?);
            ndi.set_hover(&pos).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Track `n_rows` (1..=256) setpoint rows `[x y z vx vy vz yaw]`, one per `dt` from the
/// next step on; the acceleration fed forward is the difference of consecutive velocity
/// rows over `dt`. Errors as [`crate::quadrs_mpc_set_reference`].
///
/// # Safety
/// `n` NULL or a live object from [`quadrs_ndi_new`]; `rows` NULL or `7 n_rows` doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_set_reference(
    n: *mut QuadrsNdi,
    rows: *const f64,
    n_rows: usize,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(n, "n", |ndi| {
            let v = rows_view(rows, n_rows, ndi.reference().capacity())?;
            ndi.set_reference(v).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// The command `u[4]` (N) for the true state `x[12]` at time `t` (s), as Rust's
/// `Controller::step` of `Ndi` (no wind compensation). Advances the integrators.
/// `QUADRS_CODE_WARN_FALLBACK`: the inversion was singular, the hover fallback applied.
/// Errors (`u` untouched): NULL, non-finite.
///
/// # Safety
/// `n` NULL or a live object from [`quadrs_ndi_new`]; `x` NULL or 12 doubles; `u` NULL
/// or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_step(
    n: *mut QuadrsNdi,
    t: f64,
    x: *const f64,
    u: *mut f64,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(n, "n", |ndi| {
            let x = State::from(read_finite::<12>(x, "x")?);
            let u = out_ptr(u, "u")?;
            let t = finite_time(t)?;
            let cmd = ndi
                .step(t, &Observation::perfect(x, Input::zeros()))
                .map_err(Fail::run)?;
            write_array(u, &cmd.into());
            Ok(if ndi.last_internals().fallback {
                warn(
                    QuadrsCode::WarnFallback,
                    "the inversion was singular; the hover fallback was applied",
                )
            } else {
                QuadrsCode::Ok
            })
        })
    }
}

/// Clear the integrators (the reference is kept).
///
/// # Safety
/// `n` NULL or a live object from [`quadrs_ndi_new`].
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_reset(n: *mut QuadrsNdi) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(n, "n", |ndi| {
            ndi.reset();
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Free NDI; NULL is a no-op.
///
/// # Safety
/// `n` NULL or an object from [`quadrs_ndi_new`] not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ndi_free(n: *mut QuadrsNdi) {
    // SAFETY: pointer contract of this function.
    unsafe { free_handle(n) }
}

/// Write ANDI's defaults (Rust's `AndiSettings::default()`: NDI's law with the slower
/// horizontal outer loop, and the 18-state wind filter with the wind rate estimated) to
/// `*ndi` and `*ukf`; a NULL pointer is skipped.
///
/// # Safety
/// `ndi` NULL or writable for one `QuadrsNdiSettings`, `ukf` NULL or writable for one
/// `QuadrsUkfSettings`.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_settings_default(
    ndi: *mut QuadrsNdiSettings,
    ukf: *mut QuadrsUkfSettings,
) {
    let d = AndiSettings::default();
    if !ndi.is_null() {
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { ndi.write_unaligned(QuadrsNdiSettings::from_rust(&d.ndi)) };
    }
    if !ukf.is_null() {
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { ukf.write_unaligned(QuadrsUkfSettings::from_rust(&d.ukf, &d.x0)) };
    }
}

/// Build ANDI for the model `p`: the NDI law with `ndi`, on the estimate of the wind UKF
/// with `ukf` (`ukf->dt` must equal `ndi->dt`; `ukf->x0` is the initial estimate of what
/// the measurement set does not measure). [`quadrs_andi_settings_default`] writes
/// Rust's `AndiSettings::default()` into both. Tracks the figure-8 until a setpoint is set. `*out` is
/// the object, or NULL on any error.
///
/// # Safety
/// `p`, `ndi`, `ukf` NULL or readable (`struct_size` set); `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_new(
    p: *const QuadrsParams,
    ndi: *const QuadrsNdiSettings,
    ukf: *const QuadrsUkfSettings,
    out: *mut *mut QuadrsAndi,
) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        unsafe { clear_out(out, "out") }?;
        let model = unsafe { read_model(p) }?;
        let ndi = unsafe { read_settings(ndi, "ndi") }?;
        let ukf = unsafe { read_settings(ukf, "ukf") }?;
        let (ukf_settings, x0) = ukf.to_rust().map_err(Fail::setup)?;
        let settings = AndiSettings {
            ndi: ndi.to_rust().map_err(Fail::setup)?,
            ukf: ukf_settings,
            x0,
            ..AndiSettings::default()
        };
        let andi = Andi::new(model, AnyReference::default(), settings).map_err(Fail::setup)?;
        // SAFETY: `out` checked non-NULL above.
        unsafe { publish(out, andi) };
        Ok(QuadrsCode::Ok)
    })
}

/// Hold `position[3]` (m) with yaw 0 from the next step on.
///
/// # Safety
/// `a` NULL or a live object from [`quadrs_andi_new`]; `position` NULL or 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_set_hover(a: *mut QuadrsAndi, position: *const f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(a, "a", |andi| {
            let pos = Vector3::from(read_finite::<3>(position, "position")?);
            andi.set_hover(&pos).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Track setpoint rows, as [`quadrs_ndi_set_reference`].
///
/// # Safety
/// `a` NULL or a live object from [`quadrs_andi_new`]; `rows` NULL or `7 n_rows` doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_set_reference(
    a: *mut QuadrsAndi,
    rows: *const f64,
    n_rows: usize,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(a, "a", |andi| {
            // ANDI's law is NDI's: the same capacity
            let v = rows_view(
                rows,
                n_rows,
                quad_ctrl::control::setpoint::DEFAULT_SETPOINT_ROWS,
            )?;
            andi.set_reference(v).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// The command `u[4]` (N) at time `t` (s) from the measurement `y[12]` (the full set:
/// position, velocity, Euler angles, Euler rates, in state layout; a component outside
/// the filter's measurement set is ignored and may be NaN) and `u_applied[4]`, the
/// thrusts applied over the last period (N; ignored at the first step, a non-finite
/// entry makes the filter predict with ANDI's own last command). As Rust's
/// `Controller::step` of `Andi`. `QUADRS_CODE_WARN_FALLBACK`: the filter applied a
/// fallback this step (skipped update, restart). Errors (`u` untouched): NULL,
/// non-finite `t`, and a non-finite measurement with no usable estimate.
///
/// # Safety
/// `a` NULL or a live object from [`quadrs_andi_new`]; `y` NULL or 12 doubles;
/// `u_applied` NULL or 4 doubles; `u` NULL or 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_step(
    a: *mut QuadrsAndi,
    t: f64,
    y: *const f64,
    u_applied: *const f64,
    u: *mut f64,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(a, "a", |andi| {
            let y = State::from(read_array::<12>(y, "y")?);
            let last = Input::from(read_array::<4>(u_applied, "u_applied")?);
            let u = out_ptr(u, "u")?;
            let t = finite_time(t)?;
            let before = andi.fallback_count();
            let obs = Observation {
                // ANDI does not read the true state; the measurement stands in
                state: y,
                measurement: y,
                last_input: last,
            };
            let cmd = andi.step(t, &obs).map_err(Fail::run)?;
            write_array(u, &cmd.into());
            Ok(if andi.fallback_count() > before {
                warn(
                    QuadrsCode::WarnFallback,
                    "the wind filter applied a fallback (skipped update or restart)",
                )
            } else {
                QuadrsCode::Ok
            })
        })
    }
}

/// ANDI's current estimate: state `x[12]` and wind force `wind[3]` (N, inertial).
///
/// # Safety
/// `a` NULL or a live object from [`quadrs_andi_new`]; `x` NULL or 12 writable doubles,
/// `wind` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_state(
    a: *const QuadrsAndi,
    x: *mut f64,
    wind: *mut f64,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle_ref(a, "a", |andi| {
            let x = out_ptr(x, "x")?;
            let wind = out_ptr(wind, "wind")?;
            let f = andi.filter();
            write_array(x, &f.state().into());
            write_array(wind, &f.wind().into());
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Back to the state after construction: integrators cleared, the filter primes again at
/// the next measurement (the reference is kept).
///
/// # Safety
/// `a` NULL or a live object from [`quadrs_andi_new`].
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_reset(a: *mut QuadrsAndi) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(a, "a", |andi| {
            andi.reset();
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Free ANDI; NULL is a no-op.
///
/// # Safety
/// `a` NULL or an object from [`quadrs_andi_new`] not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn quadrs_andi_free(a: *mut QuadrsAndi) {
    // SAFETY: pointer contract of this function.
    unsafe { free_handle(a) }
}
