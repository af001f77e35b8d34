//! The Euler–Lagrange quadrotor model in control-affine form (report eq. 2.31).
//!
//! ```text
//! m xi''        = -A xi' + [0 0 -m g]^T + R(eta) [0 0 T]^T + F_ext        (2.28)
//! J(eta) eta''  = -J'(eta) eta' + dL/deta + W(eta)^T M_B                   (2.29, corrected)
//! ```
//! with `J(eta) = W^T I W` (2.18), `W` the Euler-rate to body-rate map (2.13) and
//! `dL/deta_k = eta'^T W^T I (dW/deta_k) eta'`. The report maps the body moment with
//! the rotation matrix (`R M_B`); the generalized moment conjugate to the Euler angles
//! is `W^T M_B` (the virtual work `M_B . omega = M_B . W eta'`). With that, the model
//! equals Newton–Euler rigid-body dynamics `I w' = M - w x I w`; see `docs/model.md`.

use crate::error::{check_finite, DynError};
#[cfg(not(feature = "std"))]
use crate::math::Float as _;
use crate::mixer::Mixer;
use crate::params::Params;
use crate::state::{Input, State, IDX_EUL, IDX_RATE, IDX_VEL, NU, NX};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// Body-to-inertial rotation `R = Rz(psi) Ry(theta) Rx(phi)` (the matrix of eq. 2.8).
#[inline]
pub fn rotation(euler: &Vector3<f64>) -> Matrix3<f64> {
    Trig::new(euler).r()
}

/// Euler-rate to body-rate map `W(eta)`, `omega = W eta'` (eq. 2.13).
#[inline]
pub fn euler_rate_matrix(euler: &Vector3<f64>) -> Matrix3<f64> {
    Trig::new(euler).w()
}

/// Partial derivatives `dW/dphi`, `dW/dtheta` (W does not depend on psi).
#[inline]
fn euler_rate_matrix_partials(euler: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>) {
    let (sf, cf) = euler[0].sin_cos();
    let (st, ct) = euler[1].sin_cos();
    #[rustfmt::skip]
    let dphi = Matrix3::new(
        0.0, 0.0, 0.0,
        0.0, -sf, ct * cf,
        0.0, -cf, -sf * ct,
    );
    #[rustfmt::skip]
    let dtheta = Matrix3::new(
        0.0, 0.0, -ct,
        0.0, 0.0, -st * sf,
        0.0, 0.0, -cf * st,
    );
    (dphi, dtheta)
}

/// Sines and cosines of the Euler angles, computed once per evaluation.
#[derive(Clone, Copy)]
struct Trig {
    sf: f64,
    cf: f64,
    st: f64,
    ct: f64,
    sp: f64,
    cp: f64,
}

impl Trig {
    #[inline]
    fn new(euler: &Vector3<f64>) -> Self {
        let (sf, cf) = euler[0].sin_cos();
        let (st, ct) = euler[1].sin_cos();
        let (sp, cp) = euler[2].sin_cos();
        Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        }
    }

    /// `R = Rz(psi) Ry(theta) Rx(phi)`, the matrix of eq. 2.8.
    #[inline]
    fn r(&self) -> Matrix3<f64> {
        let Self {
            sf,
            cf,
            st,
            ct,
            sp,
            cp,
        } = *self;
        #[rustfmt::skip]
        let r = Matrix3::new(
            ct * cp, cp * st * sf - cf * sp, cf * cp * st + sf * sp,
            ct * sp, cf * cp + st * sf * sp, cf * st * sp - cp * sf,
            -st,     ct * sf,                ct * cf,
        );
        r
    }

    /// Third column of `R` (eq. 2.8): the thrust direction in the inertial frame.
    #[inline]
    fn thrust_dir(&self) -> Vector3<f64> {
        Vector3::new(
            self.cf * self.cp * self.st + self.sf * self.sp,
            self.cf * self.st * self.sp - self.cp * self.sf,
            self.ct * self.cf,
        )
    }

    /// `W(eta)` of eq. 2.13.
    #[inline]
    fn w(&self) -> Matrix3<f64> {
        let Self { sf, cf, st, ct, .. } = *self;
        #[rustfmt::skip]
        let w = Matrix3::new(
            1.0, 0.0, -st,
            0.0, cf,  ct * sf,
            0.0, -sf, cf * ct,
        );
        w
    }

    /// `W(eta)^{-1}` in closed form (`det W = cos theta`; non-finite at gimbal lock).
    #[inline]
    fn w_inv(&self) -> Matrix3<f64> {
        let Self { sf, cf, st, ct, .. } = *self;
        let sec = 1.0 / ct;
        #[rustfmt::skip]
        let wi = Matrix3::new(
            1.0, sf * st * sec, cf * st * sec,
            0.0, cf,            -sf,
            0.0, sf * sec,      cf * sec,
        );
        wi
    }
}

/// The rotational terms of eq. 2.29 at one state: `J(eta)`, `J'(eta) eta'` and `dL/deta`.
#[derive(Debug, Clone, Copy)]
pub struct RotationalTerms {
    /// `J(eta) = W^T I W` (kg m^2).
    pub j: Matrix3<f64>,
    /// Coriolis term `J'(eta) eta'` (N m).
    pub jdot_etadot: Vector3<f64>,
    /// `dL/deta` (N m): the gradient of the rotational kinetic energy in the angles.
    pub dl_deta: Vector3<f64>,
    /// `W(eta)` (-).
    pub w: Matrix3<f64>,
}

/// The quadrotor model: validated parameters plus cached derived quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadrotor {
    params: Params,
    inertia: Matrix3<f64>,
    inv_inertia: Vector3<f64>,
    mixer: Mixer,
}

impl Quadrotor {
    /// Build the model; fails if the parameters are invalid.
    pub fn new(params: Params) -> Result<Self, DynError> {
        params.validate()?;
        Ok(Self {
            params,
            inertia: Matrix3::from_diagonal(&Vector3::new(params.ix, params.iy, params.iz)),
            inv_inertia: Vector3::new(1.0 / params.ix, 1.0 / params.iy, 1.0 / params.iz),
            mixer: Mixer::new(&params)?,
        })
    }

    /// The parameters.
    #[inline]
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The mixer (rotor thrusts to body wrench).
    #[inline]
    pub fn mixer(&self) -> &Mixer {
        &self.mixer
    }

    /// Inertia tensor `I` (kg m^2), diagonal.
    #[inline]
    pub fn inertia(&self) -> &Matrix3<f64> {
        &self.inertia
    }

    /// Input that holds hover: every rotor at `m g / 4` (N).
    #[inline]
    pub fn hover_input(&self) -> Input {
        Input::repeat(self.params.hover_thrust())
    }

    /// `J(eta)`, `J'(eta) eta'` and `dL/deta` of eq. 2.27-2.29.
    pub fn rotational_terms(&self, euler: &Vector3<f64>, rates: &Vector3<f64>) -> RotationalTerms {
        let w = euler_rate_matrix(euler);
        let (dw_dphi, dw_dtheta) = euler_rate_matrix_partials(euler);
        // W' = dW/dphi phi' + dW/dtheta theta'
        let wdot = dw_dphi * rates[0] + dw_dtheta * rates[1];
        let iw = self.inertia * w;
        let j = w.transpose() * iw;
        // J' = W'^T I W + W^T I W'
        let jdot = wdot.transpose() * iw + iw.transpose() * wdot;
        let omega = w * rates;
        let i_omega = self.inertia * omega;
        // dT/deta_k = (I W eta')^T (dW/deta_k eta'), T = 1/2 eta'^T J eta'
        let dl_deta = Vector3::new(
            i_omega.dot(&(dw_dphi * rates)),
            i_omega.dot(&(dw_dtheta * rates)),
            0.0,
        );
        RotationalTerms {
            j,
            jdot_etadot: jdot * rates,
            dl_deta,
            w,
        }
    }

    /// Drift `f(x)` of eq. 2.31 with an external inertial force `f_ext` (N) acting on
    /// the centre of mass (wind). Unforced dynamics: gravity, drag, Coriolis.
    pub fn drift(&self, x: &State, f_ext: &Vector3<f64>) -> State {
        let p = &self.params;
        let vel = x.fixed_rows::<3>(IDX_VEL).into_owned();
        let euler = x.fixed_rows::<3>(IDX_EUL).into_owned();
        let rates = x.fixed_rows::<3>(IDX_RATE).into_owned();
        let mut dx = State::zeros();
        dx.fixed_rows_mut::<3>(0).copy_from(&vel);
        let acc = (-p.drag * vel + f_ext) / p.mass - Vector3::new(0.0, 0.0, p.g);
        dx.fixed_rows_mut::<3>(IDX_VEL).copy_from(&acc);
        dx.fixed_rows_mut::<3>(IDX_EUL).copy_from(&rates);
        let etadd = self.euler_accel(&Trig::new(&euler), &rates, &Vector3::zeros());
        dx.fixed_rows_mut::<3>(IDX_RATE).copy_from(&etadd);
        dx
    }

    /// `eta'' = J^{-1} (W^T M_B + dL/deta - J' eta')` (eq. 2.29, corrected).
    ///
    /// Same terms as [`Quadrotor::rotational_terms`], evaluated without forming
    /// `J`: with `J = W^T I W`, `J^{-1} = W^{-1} I^{-1} W^{-T}` and `W^{-1}` is
    /// closed-form.
    #[inline]
    fn euler_accel(&self, tr: &Trig, rates: &Vector3<f64>, m_b: &Vector3<f64>) -> Vector3<f64> {
        let Trig { sf, cf, st, ct, .. } = *tr;
        let (fd, td) = (rates[0], rates[1]);
        let w = tr.w();
        // dW/dphi eta' and dW/dtheta eta' (W does not depend on psi)
        let dwf_r = Vector3::new(
            0.0,
            -sf * rates[1] + ct * cf * rates[2],
            -cf * rates[1] - sf * ct * rates[2],
        );
        let dwt_r = Vector3::new(-ct * rates[2], -st * sf * rates[2], -cf * st * rates[2]);
        let omega = w * rates;
        let i_omega = self.inertia * omega;
        // W' eta' and W'^T (I omega), W' = dW/dphi phi' + dW/dtheta theta'
        let wdot_r = dwf_r * fd + dwt_r * td;
        #[rustfmt::skip]
        let wdot = Matrix3::new(
            0.0, 0.0,      -ct * td,
            0.0, -sf * fd, ct * cf * fd - st * sf * td,
            0.0, -cf * fd, -sf * ct * fd - cf * st * td,
        );
        // J' eta' = W'^T I W eta' + W^T I W' eta'
        let jdot_r = wdot.transpose() * i_omega + w.transpose() * (self.inertia * wdot_r);
        let dl = Vector3::new(i_omega.dot(&dwf_r), i_omega.dot(&dwt_r), 0.0);
        let rhs = w.transpose() * m_b + dl - jdot_r;
        let wi = tr.w_inv();
        // W^{-T} rhs, then I^{-1}, then W^{-1}
        let b = wi.transpose() * rhs;
        let b = Vector3::new(
            b[0] * self.inv_inertia[0],
            b[1] * self.inv_inertia[1],
            b[2] * self.inv_inertia[2],
        );
        wi * b
    }

    /// The body moment `M_B` (N m) that gives the Euler acceleration `etadd` (rad/s^2) at
    /// the attitude `euler` and Euler rates `rates`: eq. 2.29 solved for the moment,
    /// `M_B = W^{-T} (J etadd + J' eta' - dL/deta)`. At hover (`eta = eta' = 0`) this is
    /// `I etadd`, the hover model's moment. Non-finite at the Euler singularity
    /// (`cos theta = 0`).
    pub fn moment_for_euler_accel(
        &self,
        euler: &Vector3<f64>,
        rates: &Vector3<f64>,
        etadd: &Vector3<f64>,
    ) -> Vector3<f64> {
        let rt = self.rotational_terms(euler, rates);
        let rhs = rt.j * etadd + rt.jdot_etadot - rt.dl_deta;
        Trig::new(euler).w_inv().transpose() * rhs
    }

    /// Input matrix `g(x)` of eq. 2.31 (12 x 4), with the corrected moment map
    /// `J^{-1} W^T G_eta`.
    pub fn input_matrix(&self, x: &State) -> SMatrix<f64, NX, NU> {
        let p = &self.params;
        let euler = x.fixed_rows::<3>(IDX_EUL).into_owned();
        let tr = Trig::new(&euler);
        let mut g = SMatrix::<f64, NX, NU>::zeros();
        let thrust_dir = tr.thrust_dir() / p.mass;
        let g_eta = self.mixer.matrix.fixed_rows::<3>(1).into_owned();
        // J^{-1} W^T G_eta = W^{-1} I^{-1} G_eta
        let ig = Matrix3::from_diagonal(&self.inv_inertia) * g_eta;
        let rot = tr.w_inv() * ig;
        for k in 0..NU {
            g.fixed_view_mut::<3, 1>(IDX_VEL, k).copy_from(&thrust_dir);
            g.fixed_view_mut::<3, 1>(IDX_RATE, k)
                .copy_from(&rot.column(k));
        }
        g
    }

    /// Full derivative `x' = f(x) + g(x) u` with an external inertial force (N).
    ///
    /// Computed without forming `g(x)`: the thrust acts along the body z axis
    /// and the generalized moment is `W^T M_B`. The Euler-angle model is
    /// singular at `theta = +-pi/2` (gimbal lock, `det W = cos theta`): there
    /// the angular part is huge or non-finite; keep `|theta| < pi/2`.
    pub fn derivative(&self, x: &State, u: &Input, f_ext: &Vector3<f64>) -> State {
        let p = &self.params;
        let vel = x.fixed_rows::<3>(IDX_VEL).into_owned();
        let euler = x.fixed_rows::<3>(IDX_EUL).into_owned();
        let rates = x.fixed_rows::<3>(IDX_RATE).into_owned();
        let wrench = self.mixer.wrench(u);
        let tr = Trig::new(&euler);
        let mut dx = State::zeros();
        dx.fixed_rows_mut::<3>(0).copy_from(&vel);
        let acc = (tr.thrust_dir() * wrench[0] - p.drag * vel + f_ext) / p.mass
            - Vector3::new(0.0, 0.0, p.g);
        dx.fixed_rows_mut::<3>(IDX_VEL).copy_from(&acc);
        dx.fixed_rows_mut::<3>(IDX_EUL).copy_from(&rates);
        let m_b = Vector3::new(wrench[1], wrench[2], wrench[3]);
        let etadd = self.euler_accel(&tr, &rates, &m_b);
        dx.fixed_rows_mut::<3>(IDX_RATE).copy_from(&etadd);
        dx
    }

    /// [`Quadrotor::derivative`] with every argument checked for finiteness.
    pub fn try_derivative(
        &self,
        x: &State,
        u: &Input,
        f_ext: &Vector3<f64>,
    ) -> Result<State, DynError> {
        check_finite("x", x.as_slice())?;
        check_finite("u", u.as_slice())?;
        check_finite("wind", f_ext.as_slice())?;
        Ok(self.derivative(x, u, f_ext))
    }
}
