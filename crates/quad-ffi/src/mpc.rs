//! The constrained MPC (`quad_ctrl::control::mpc::Mpc`) behind `QuadrsMpc`.

use crate::error::{
    clear_out, finite_time, flag, free_handle, guard, opaque, out_ptr, publish, read_finite,
    read_settings, warn, with_handle, with_handle_ref, write_array, Fail, Handle, QuadrsCode,
};
use crate::model::{read_model, QuadrsParams};
use core::ffi::{c_int, c_uint};
use nalgebra::Vector3;
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus, SolvePath};
use quad_ctrl::{Controller, CtrlError};
use quad_dyn::{AnyReference, RotorLimits, State};

/// Settings of the MPC. Always start from [`quadrs_mpc_settings_default`] (it sets
/// `struct_size`), then change fields. Flags are `int` 0 or 1.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsMpcSettings {
    /// `sizeof(QuadrsMpcSettings)` of the caller's header, set by
    /// [`quadrs_mpc_settings_default`]; lets fields be added later (`docs/ffi.md`).
    pub struct_size: usize,
    /// Prediction horizon `N` (steps), 1..=10000. Default 50 (1 s at 20 ms).
    pub horizon: usize,
    /// Control period = prediction step (s), finite and > 0. Default 0.02.
    pub dt: f64,
    /// Vertical-speed bound `|vz| <= vz_max` over the horizon (report Table 4.2): 1 on,
    /// 0 off (Table 4.1). Default 1.
    pub state_constraints: c_int,
    /// Vertical-speed bound (m/s), finite and > 0. Default 1.5.
    pub vz_max: f64,
    /// Tilt limit (rad), in (0, 1.24]. Default 1.15.
    pub max_tilt: f64,
    /// Diagonal of the state weight `Q` (1/state-unit^2), finite and >= 0. Default the
    /// report's `[100 100 50 5 5 5 15 15 15 1 1 1]`.
    pub q: [f64; 12],
    /// Diagonal of the input weight `R` on `u - u_hover` (1/N^2), finite and > 0.
    /// Default `1e-3` each.
    pub r: [f64; 4],
    /// Wall-clock deadline of one step (s): 0 = none (the default), else finite and > 0
    /// (`MpcSettings::deadline`). When it passes before a plan is certified, the step
    /// applies the shifted previous plan (else the saturated LQR move), returns
    /// `QUADRS_CODE_WARN_DEADLINE` and `QuadrsMpcInfo.status` is
    /// `QUADRS_MPC_STATUS_DEADLINE`; Clarabel, when called, gets the time that is left.
    pub deadline: f64,
    /// The vz bound is soft (exact penalty; the QP is always feasible): 1, or hard: 0
    /// (the QP can be infeasible, then the fallback applies). Default 1.
    pub vz_soft: c_int,
    /// Exact-penalty weight of the soft vz bound (cost per m/s), finite and > 0. Default 1e4.
    pub soft_penalty: f64,
    /// Soft tilt bounds (the octagon inscribed in `max_tilt`'s cone): 1 on. Default 1.
    pub tilt_constraints: c_int,
    /// Soft rate bounds `max_rate`, `max_yaw_rate`: 1 on. Default 1.
    pub rate_constraints: c_int,
    /// Roll and pitch rate limit of the prediction (rad/s), finite and > 0. Default 5.
    pub max_rate: f64,
    /// Yaw rate limit of the prediction (rad/s), finite and > 0. Default 3.
    pub max_yaw_rate: f64,
    /// Exact-penalty weight of the tilt and rate bounds (cost per rad or rad/s), finite
    /// and > 0. Default 1e6.
    pub envelope_penalty: f64,
    /// The certified fast path ahead of Clarabel: 1 on. Default 1.
    pub fast_path: c_int,
    /// Clarabel's iteration limit, >= 1. Default 100.
    pub max_iter: c_uint,
    /// Clarabel's gap and feasibility tolerance, in (0, 1). Default 1e-11.
    pub tol: f64,
    /// Smallest rotor speed over hover speed (-), finite and >= 0. Default 0.25
    /// (thrust `0.0625 m g / 4`).
    pub min_speed_ratio: f64,
    /// Largest rotor speed over hover speed (-), finite and > `min_speed_ratio`. Default
    /// 1.75 (thrust `3.0625 m g / 4`).
    pub max_speed_ratio: f64,
    /// Largest position error the QP sees (m), > 0; `INFINITY` turns the reference
    /// governor off. Default 3.
    pub max_position_error: f64,
    /// Envelope bound on the predicted vertical speed (m/s) when `state_constraints` is
    /// 0, soft with `envelope_penalty`; >= 2, `INFINITY` turns it off. Default 5
    /// (`MpcSettings::max_vertical_speed`).
    pub max_vertical_speed: f64,
}

impl QuadrsMpcSettings {
    /// The C view of Rust settings (`deadline`: infinity -> 0).
    pub fn from_rust(s: &MpcSettings) -> Self {
        Self {
            struct_size: core::mem::size_of::<Self>(),
            horizon: s.horizon,
            dt: s.dt,
            state_constraints: c_int::from(s.state_constraints),
            vz_max: s.vz_max,
            max_tilt: s.max_tilt,
            q: s.q,
            r: s.r,
            deadline: if s.deadline.is_finite() {
                s.deadline
            } else {
                0.0
            },
            vz_soft: c_int::from(s.vz_soft),
            soft_penalty: s.soft_penalty,
            tilt_constraints: c_int::from(s.tilt_constraints),
            rate_constraints: c_int::from(s.rate_constraints),
            max_rate: s.max_rate,
            max_yaw_rate: s.max_yaw_rate,
            envelope_penalty: s.envelope_penalty,
            fast_path: c_int::from(s.fast_path),
            max_iter: s.max_iter,
            tol: s.tol,
            min_speed_ratio: s.limits.min_speed_ratio,
            max_speed_ratio: s.limits.max_speed_ratio,
            max_position_error: s.max_position_error,
            max_vertical_speed: s.max_vertical_speed,
        }
    }

    /// The Rust settings (every other field at its Rust default). Checks the flags and
    /// the deadline; the rest is validated by `Mpc::new`.
    pub fn to_rust(&self) -> Result<MpcSettings, CtrlError> {
        let f = |v: c_int, name| {
            flag(v, name).map_err(|_| CtrlError::InvalidSetting {
                name,
                reason: "must be 0 or 1",
            })
        };
        // C's 0 (none) is Rust's infinity.
        let deadline = if self.deadline == 0.0 {
            f64::INFINITY
        } else if self.deadline.is_finite() && self.deadline > 0.0 {
            self.deadline
        } else {
            return Err(CtrlError::InvalidSetting {
                name: "deadline",
                reason: "must be 0 (none) or finite and > 0 (s)",
            });
        };
        Ok(MpcSettings {
            horizon: self.horizon,
            dt: self.dt,
            state_constraints: f(self.state_constraints, "state_constraints")?,
            vz_max: self.vz_max,
            max_tilt: self.max_tilt,
            q: self.q,
            r: self.r,
            deadline,
            vz_soft: f(self.vz_soft, "vz_soft")?,
            soft_penalty: self.soft_penalty,
            tilt_constraints: f(self.tilt_constraints, "tilt_constraints")?,
            rate_constraints: f(self.rate_constraints, "rate_constraints")?,
            max_rate: self.max_rate,
            max_yaw_rate: self.max_yaw_rate,
            envelope_penalty: self.envelope_penalty,
            fast_path: f(self.fast_path, "fast_path")?,
            max_iter: self.max_iter,
            tol: self.tol,
            limits: RotorLimits {
                min_speed_ratio: self.min_speed_ratio,
                max_speed_ratio: self.max_speed_ratio,
            },
            max_position_error: self.max_position_error,
            max_vertical_speed: self.max_vertical_speed,
            ..MpcSettings::default()
        })
    }
}

/// What the last [`quadrs_mpc_step`] applied (`QuadrsMpcInfo.status`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuadrsMpcStatus {
    /// No step since construction or reset.
    NotRun = 0,
    /// The QP was solved; its first move was applied.
    Solved = 1,
    /// The QP failed; the previous plan, shifted, was applied.
    FallbackShifted = 2,
    /// The QP failed and no plan was left; the saturated LQR move was applied.
    FallbackLqr = 3,
    /// The deadline passed before a plan was certified; the shifted previous plan (else
    /// the saturated LQR move) was applied.
    Deadline = 4,
    /// The work budget (`MpcSettings::max_work`) ran out; applied as on a deadline.
    WorkBudget = 5,
}

impl From<MpcStatus> for QuadrsMpcStatus {
    fn from(s: MpcStatus) -> Self {
        match s {
            MpcStatus::NotRun => Self::NotRun,
            MpcStatus::Solved => Self::Solved,
            MpcStatus::FallbackShifted => Self::FallbackShifted,
            MpcStatus::FallbackLqr => Self::FallbackLqr,
            MpcStatus::Deadline => Self::Deadline,
            MpcStatus::WorkBudget => Self::WorkBudget,
        }
    }
}

/// Which solver answered the last step (`QuadrsMpcInfo.path`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuadrsSolvePath {
    /// No step yet, or no solver produced the applied plan (the deadline passed first).
    None = 0,
    /// Fast path: the unconstrained plan, feasible (certified).
    Unconstrained = 1,
    /// Fast path: an active-set plan certified by the KKT conditions.
    ActiveSet = 2,
    /// Clarabel (the fast path declined or is off).
    Clarabel = 3,
    /// Fast path: the interior-point tier (every row held, converged to its tolerances).
    InteriorPoint = 4,
}

impl From<SolvePath> for QuadrsSolvePath {
    fn from(p: SolvePath) -> Self {
        match p {
            SolvePath::None => Self::None,
            SolvePath::Unconstrained => Self::Unconstrained,
            SolvePath::ActiveSet => Self::ActiveSet,
            SolvePath::Clarabel => Self::Clarabel,
            SolvePath::InteriorPoint => Self::InteriorPoint,
        }
    }
}

/// What the MPC did at its last step, and counters since construction or reset.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsMpcInfo {
    /// A [`QuadrsMpcStatus`].
    pub status: c_int,
    /// A [`QuadrsSolvePath`].
    pub path: c_int,
    /// Wall-clock time of the last step's QP update and solve, fallback included (s).
    pub solve_time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Steps that applied a fallback.
    pub fallbacks: u64,
    /// Steps whose deadline or work budget ran out before a plan was certified.
    pub deadline_misses: u64,
    /// Steps answered by the fast path (unconstrained or active set).
    pub fast_steps: u64,
    /// Steps on which Clarabel was called.
    pub clarabel_steps: u64,
}

/// The MPC (opaque). Build with [`quadrs_mpc_new`], free with [`quadrs_mpc_free`].
/// One thread at a time.
pub struct QuadrsMpc(Handle<Mpc>);
opaque!(QuadrsMpc, Mpc);

/// Write the Rust defaults of the MPC (`MpcSettings::default()`, `deadline` 0) with
/// `struct_size` to `*out`; NULL is a no-op.
///
/// # Safety
/// `out` is NULL or valid for writing one `QuadrsMpcSettings`.
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_settings_default(out: *mut QuadrsMpcSettings) {
    if !out.is_null() {
        let s = QuadrsMpcSettings::from_rust(&MpcSettings::default());
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { out.write_unaligned(s) };
    }
}

/// Build the MPC for the model `p` with settings `s` (validated; the QP and its solver
/// are built once here), tracking the report's figure-8 until [`quadrs_mpc_set_hover`]
/// or [`quadrs_mpc_set_reference`]. On success `*out` is the new object; on any error
/// `*out` is NULL and the code says why (`quadrs_last_error` names the setting).
///
/// # Safety
/// `p`, `s` are NULL or point to readable structs (`s->struct_size` set); `out` is NULL
/// or valid for writing one pointer.
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_new(
    p: *const QuadrsParams,
    s: *const QuadrsMpcSettings,
    out: *mut *mut QuadrsMpc,
) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        unsafe { clear_out(out, "out") }?;
        let model = unsafe { read_model(p) }?;
        let s = unsafe { read_settings(s, "s") }?;
        let settings = s.to_rust().map_err(Fail::setup)?;
        let mpc = Mpc::new(model, AnyReference::default(), settings).map_err(Fail::setup)?;
        // SAFETY: `out` checked non-NULL above.
        unsafe { publish(out, mpc) };
        Ok(QuadrsCode::Ok)
    })
}

/// Hold `position[3]` (m, inertial) with yaw 0 from the next step on, replacing the
/// reference. Errors: NULL, non-finite.
///
/// # Safety
/// `m` is NULL or a live object from [`quadrs_mpc_new`]; `position` is NULL or points to
/// 3 doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_set_hover(m: *mut QuadrsMpc, position: *const f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(m, "m", |mpc| {
            let pos = Vector3::from(read_finite::<3>(position, "position")?);
            mpc.set_hover(&pos).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Read `n_rows` setpoint rows from `rows` (7 doubles each, row-major) into a slice view.
///
/// # Safety
/// `rows` is NULL or points to `7 n_rows` readable doubles.
pub(crate) unsafe fn rows_view<'a>(
    rows: *const f64,
    n_rows: usize,
    capacity: usize,
) -> Result<&'a [[f64; 7]], Fail> {
    if rows.is_null() {
        return Err(Fail::null("rows"));
    }
    if n_rows == 0 {
        return Err(Fail::new(
            QuadrsCode::ErrArgument,
            "`n_rows` must be >= 1 (rows [x y z vx vy vz yaw])",
        ));
    }
    if n_rows > capacity {
        return Err(Fail::new(
            QuadrsCode::ErrArgument,
            "`n_rows` is more than this object holds (the MPC: horizon + 1; NDI, ANDI: 256)",
        ));
    }
    if rows.align_offset(core::mem::align_of::<f64>()) != 0 {
        return Err(Fail::new(
            QuadrsCode::ErrArgument,
            "`rows` must be aligned as double",
        ));
    }
    // SAFETY: non-NULL, aligned, and `7 n_rows` doubles readable (caller's contract);
    // n_rows <= capacity bounds the size. [f64; 7] has the layout of 7 doubles.
    let v = unsafe { core::slice::from_raw_parts(rows.cast::<[f64; 7]>(), n_rows) };
    if v.iter().flatten().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(Fail::new(
            QuadrsCode::ErrNonFinite,
            "`rows` holds NaN or infinity",
        ))
    }
}

/// Track `n_rows` setpoint rows `[x y z vx vy vz yaw]` (m, m/s, rad; row-major, 7
/// doubles per row), row `k` for stage `k` from the next step on (one per `dt`); fewer
/// than `horizon + 1` rows hold the last. Copied: `rows` may be reused after the call.
/// Errors (reference unchanged): NULL, `n_rows` 0 or > `horizon + 1`, non-finite.
///
/// # Safety
/// `m` is NULL or a live object from [`quadrs_mpc_new`]; `rows` is NULL or points to
/// `7 n_rows` doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_set_reference(
    m: *mut QuadrsMpc,
    rows: *const f64,
    n_rows: usize,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(m, "m", |mpc| {
            let v = rows_view(rows, n_rows, mpc.reference().capacity())?;
            mpc.set_reference(v).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// The command `u[4]` (rotor thrusts, N) for the state `x[12]` at time `t` (s): the same
/// as Rust's `Mpc::control(t, x)` bit for bit. Returns 0 (QP solved), or a warning with
/// a valid finite command: `QUADRS_CODE_WARN_FALLBACK` (QP failed, fallback applied),
/// `QUADRS_CODE_WARN_DEADLINE` (the solver hit `deadline`, fallback applied). Errors
/// (`u` untouched, the MPC unchanged): NULL, non-finite `t` or `x`.
/// No heap allocation except inside a Clarabel solve (`docs/ffi.md`).
///
/// # Safety
/// `m` is NULL or a live object from [`quadrs_mpc_new`]; `x` is NULL or points to 12
/// doubles, `u` to 4 writable doubles (`u` may not overlap `x` partially).
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_step(
    m: *mut QuadrsMpc,
    t: f64,
    x: *const f64,
    u: *mut f64,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(m, "m", |mpc| {
            let x = State::from(read_finite::<12>(x, "x")?);
            let u = out_ptr(u, "u")?;
            let t = finite_time(t)?;
            let cmd = mpc.control(t, &x).map_err(Fail::run)?;
            if !cmd.iter().all(|v| v.is_finite()) {
                // never seen: the MPC's command is finite by construction
                return Err(Fail::new(
                    QuadrsCode::ErrPanic,
                    "internal error: a non-finite command was withheld (please report)",
                ));
            }
            write_array(u, &cmd.into());
            Ok(step_code(mpc))
        })
    }
}

fn step_code(mpc: &Mpc) -> QuadrsCode {
    match mpc.last_status() {
        MpcStatus::Solved | MpcStatus::NotRun => QuadrsCode::Ok,
        MpcStatus::Deadline => warn(
            QuadrsCode::WarnDeadline,
            "the step's deadline passed before a plan was certified; the fallback command was applied",
        ),
        MpcStatus::WorkBudget => warn(
            QuadrsCode::WarnDeadline,
            "the step's work budget ran out before a plan was certified; the fallback command was applied",
        ),
        MpcStatus::FallbackShifted => warn(
            QuadrsCode::WarnFallback,
            "the QP failed; the shifted previous plan was applied",
        ),
        MpcStatus::FallbackLqr => warn(
            QuadrsCode::WarnFallback,
            "the QP failed and no plan was left; the saturated LQR move was applied",
        ),
    }
}

/// Write what the last step did and the counters to `*out`.
///
/// # Safety
/// `m` is NULL or a live object from [`quadrs_mpc_new`]; `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_info(m: *const QuadrsMpc, out: *mut QuadrsMpcInfo) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle_ref(m, "m", |mpc| {
            if out.is_null() {
                return Err(Fail::null("out"));
            }
            let c = mpc.status_counts();
            let p = mpc.path_counts();
            let info = QuadrsMpcInfo {
                status: QuadrsMpcStatus::from(mpc.last_status()) as c_int,
                path: QuadrsSolvePath::from(mpc.last_path()) as c_int,
                solve_time: mpc.last_solve_time(),
                steps: c.steps(),
                fallbacks: c.fallbacks(),
                deadline_misses: c.deadline + c.work_budget,
                fast_steps: p.unconstrained + p.active_set,
                clarabel_steps: p.clarabel,
            };
            // SAFETY: non-NULL and writable (caller's contract).
            out.write_unaligned(info);
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Forget the plan, warm starts and counters (the reference is kept).
///
/// # Safety
/// `m` is NULL or a live object from [`quadrs_mpc_new`].
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_reset(m: *mut QuadrsMpc) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(m, "m", |mpc| {
            mpc.reset();
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Free the MPC; NULL is a no-op.
///
/// # Safety
/// `m` is NULL or an object from [`quadrs_mpc_new`] not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn quadrs_mpc_free(m: *mut QuadrsMpc) {
    // SAFETY: pointer contract of this function.
    unsafe { free_handle(m) }
}
