//! The model: parameters, dynamics, one RK4 step, hover thrusts, the figure-8 reference.

use crate::error::{guard, out_ptr, read_finite, write_array, Fail, QuadrsCode};
use core::ffi::c_int;
use nalgebra::Vector3;
use quad_dyn::{Figure8, Input, Params, Quadrotor, Reference, State};

/// Physical parameters (report Table 3.1; every field in SI units).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsParams {
    /// Mass (kg), finite and > 0. Default 0.468.
    pub mass: f64,
    /// Arm length, centre of mass to rotor axis (m), finite and > 0. Default 0.225.
    pub arm: f64,
    /// Inertia about body x (kg m^2), finite and > 0. Default 4.856e-3.
    pub ix: f64,
    /// Inertia about body y (kg m^2), finite and > 0. Default 4.865e-3.
    pub iy: f64,
    /// Inertia about body z (kg m^2), finite and > 0. Default 8.801e-3.
    pub iz: f64,
    /// Thrust coefficient, rotor thrust `kf w^2` (N s^2/rad^2), finite and > 0. Default 2.980e-3.
    pub kf: f64,
    /// Drag-moment coefficient, rotor moment `km w^2` (N m s^2/rad^2), finite and >= 0. Default 1.490e-3.
    pub km: f64,
    /// Linear translational drag, force `-drag v` (N s/m), finite and >= 0. Default 0.01.
    pub drag: f64,
    /// Gravitational acceleration (m/s^2), finite and > 0. Default 9.81.
    pub g: f64,
}

impl From<Params> for QuadrsParams {
    fn from(p: Params) -> Self {
        Self {
            mass: p.mass,
            arm: p.arm,
            ix: p.ix,
            iy: p.iy,
            iz: p.iz,
            kf: p.kf,
            km: p.km,
            drag: p.drag,
            g: p.g,
        }
    }
}

impl From<QuadrsParams> for Params {
    fn from(p: QuadrsParams) -> Self {
        Self {
            mass: p.mass,
            arm: p.arm,
            ix: p.ix,
            iy: p.iy,
            iz: p.iz,
            kf: p.kf,
            km: p.km,
            drag: p.drag,
            g: p.g,
        }
    }
}

/// Read and validate parameters into the model.
///
/// # Safety
/// `p` is NULL or points to a readable `QuadrsParams`.
pub(crate) unsafe fn read_model(p: *const QuadrsParams) -> Result<Quadrotor, Fail> {
    if p.is_null() {
        return Err(Fail::null("p"));
    }
    // SAFETY: `p` points to a readable QuadrsParams (caller's contract).
    let params = Params::from(unsafe { p.read_unaligned() });
    Quadrotor::new(params).map_err(Fail::params)
}

/// Write the report's parameters (Table 3.1) to `*out`; NULL is a no-op.
///
/// # Safety
/// `out` is NULL or valid for writing one `QuadrsParams`.
#[no_mangle]
pub unsafe extern "C" fn quadrs_params_default(out: *mut QuadrsParams) {
    if !out.is_null() {
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { out.write_unaligned(Params::default().into()) };
    }
}

fn finite_out(v: &State) -> Result<[f64; 12], Fail> {
    if v.iter().all(|a| a.is_finite()) {
        Ok((*v).into())
    } else {
        Err(Fail::new(
            QuadrsCode::ErrNumerical,
            "the result is not finite (the Euler-angle model is singular at theta = +-pi/2)",
        ))
    }
}

/// The model's state derivative `dx = f(x) + g(x) u` (report eq. 2.31) with rotor thrusts
/// `u[4]` (N) and an external inertial force `wind[3]` (N) on the centre of mass.
/// `x[12]`: state (m, m/s, rad, rad/s); `dx[12]`: its time derivative (units per s).
/// `dx` may alias `x`. Errors: NULL, invalid parameters, non-finite input, a non-finite
/// result (`dx` untouched).
///
/// # Safety
/// Each pointer is NULL or points to the stated number of doubles (`p` to a
/// `QuadrsParams`).
#[no_mangle]
pub unsafe extern "C" fn quadrs_dynamics(
    p: *const QuadrsParams,
    x: *const f64,
    u: *const f64,
    wind: *const f64,
    dx: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        let model = unsafe { read_model(p) }?;
        let x = State::from(unsafe { read_finite::<12>(x, "x") }?);
        let u = Input::from(unsafe { read_finite::<4>(u, "u") }?);
        let w = Vector3::from(unsafe { read_finite::<3>(wind, "wind") }?);
        let dx = out_ptr(dx, "dx")?;
        let d = finite_out(&model.derivative(&x, &u, &w))?;
        // SAFETY: `dx` points to 12 writable doubles.
        unsafe { write_array(dx, &d) };
        Ok(QuadrsCode::Ok)
    })
}

/// One classical RK4 step of length `dt` (s, finite and > 0) of [`quadrs_dynamics`] with
/// `u[4]` (N) and `wind[3]` (N) held: `x_next[12]` from `x[12]`. `x_next` may alias `x`.
/// The plant of the examples: 1 ms steps. Errors as [`quadrs_dynamics`], and
/// `QUADRS_CODE_ERR_ARGUMENT` for a bad `dt`.
///
/// # Safety
/// As [`quadrs_dynamics`].
#[no_mangle]
pub unsafe extern "C" fn quadrs_rk4_step(
    p: *const QuadrsParams,
    x: *const f64,
    u: *const f64,
    wind: *const f64,
    dt: f64,
    x_next: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        let model = unsafe { read_model(p) }?;
        let x = State::from(unsafe { read_finite::<12>(x, "x") }?);
        let u = Input::from(unsafe { read_finite::<4>(u, "u") }?);
        let w = Vector3::from(unsafe { read_finite::<3>(wind, "wind") }?);
        let out = out_ptr(x_next, "x_next")?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Fail::new(
                QuadrsCode::ErrArgument,
                "`dt` (s) must be finite and > 0",
            ));
        }
        let next = finite_out(&quad_dyn::rk4_step(&model, &x, &u, &w, dt))?;
        // SAFETY: `x_next` points to 12 writable doubles.
        unsafe { write_array(out, &next) };
        Ok(QuadrsCode::Ok)
    })
}

/// The hover thrusts `u[4]` (N, each `m g / 4`) of the model `p`.
///
/// # Safety
/// `p` is NULL or points to a `QuadrsParams`; `u` is NULL or points to 4 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_hover_input(p: *const QuadrsParams, u: *mut f64) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        let model = unsafe { read_model(p) }?;
        let out = out_ptr(u, "u")?;
        let h: [f64; 4] = model.hover_input().into();
        // SAFETY: `u` points to 4 writable doubles.
        unsafe { write_array(out, &h) };
        Ok(QuadrsCode::Ok)
    })
}

/// The report's figure-8 (the default reference of every controller) at time `t` (s)
/// as a setpoint row `row[7] = [x y z vx vy vz yaw]` (m, m/s, rad).
///
/// # Safety
/// `row` is NULL or points to 7 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_reference_figure8(t: f64, row: *mut f64) -> c_int {
    guard(|| {
        let t = crate::error::finite_time(t)?;
        let out = out_ptr(row, "row")?;
        let r = Figure8::default().sample(t);
        let v = [r.pos.x, r.pos.y, r.pos.z, r.vel.x, r.vel.y, r.vel.z, r.yaw];
        // SAFETY: `row` points to 7 writable doubles.
        unsafe { write_array(out, &v) };
        Ok(QuadrsCode::Ok)
    })
}
