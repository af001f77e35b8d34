//! Nonlinear dynamic inversion (NDI), the report's chapter 5.
//!
//! # Law
//!
//! **Outer loop** (eq. 5.4-5.11): second-order error dynamics on position give the
//! desired inertial acceleration, with an optional integral term,
//!
//! ```text
//! a_d = acc* + Kv (v* - v) + Kp (p* - p) + Ki int (p* - p) dt          (5.9-5.11 + I)
//! ```
//!
//! (for large position errors the term `Kp (p* - p)` is limited, see
//! [`NdiSettings::max_correction_speed`]).
//!
//! **Force vector** (eq. 5.12-5.14 generalized, exact for any yaw): the model's
//! translational equation `m a = R e3 T - A v + F_w - m g e3` (2.28) is solved for
//! the thrust vector that yields `a_d`,
//!
//! ```text
//! F = m (a_d + g e3) + A v - F_w_est
//! ```
//!
//! (`F_w_est` = 0 for plain NDI, the UKF's wind estimate for ANDI, eq. 6.18-6.20).
//! `F` is limited to a tilt of at most `max_tilt` from vertical by scaling its
//! horizontal part, and its vertical part is kept >= `min_vertical_force` m g.
//! The attitude that points the body z axis along `b = F / |F|` at the reference
//! yaw `psi*` solves `R(phi*, theta*, psi*) e3 = b` exactly. With
//! `b' = Rz(psi*)^T b = Ry(theta) Rx(phi) e3 = [cos phi sin theta, -sin phi, cos phi cos theta]`:
//!
//! ```text
//! phi*   = asin(b_x sin psi* - b_y cos psi*)
//! theta* = atan2(b_x cos psi* + b_y sin psi*, b_z)
//! ```
//!
//! Relation to the report: with `m a_d` in place of `F` (no gravity, drag or wind
//! in the horizontal part), eq. 5.13 is exactly the `phi*` above (divided by `|F|`);
//! eq. 5.14 writes `asin((..)/F_z)`, which equals `theta*` only when `phi* = 0`: the
//! exact value is `asin((b_x cos psi* + b_y sin psi*) / cos phi*)`, i.e. the atan2 form.
//! Eq. 5.12, `F_z = (m g + m z'') / (cos phi cos theta)`, is the thrust that the
//! `vz` row of the inversion below gives (with drag and vertical wind added): the
//! vertical part of `F` divided by the current `cos phi cos theta`.
//!
//! **Inner loop** (eq. 5.2) on `z, phi, theta, psi`: the pseudo-control is
//! `v = [vz', phi'', theta'', psi'']` with
//!
//! ```text
//! v_z   = F_z / m + f_vz(x)                   (the PID on z of the outer loop, after the tilt limit)
//! v_eta = Kp_a (eta* - eta) - Kd_a eta' + Ki_a int (eta* - eta) dt
//! ```
//!
//! and the rows `vz, phidot, thetadot, psidot` of `x' = f(x) + g(x) u`
//! ([`Quadrotor::drift`], [`Quadrotor::input_matrix`]) form an invertible 4x4 map
//! `G4`; `u = G4^{-1} (v - f4)` is exactly the pseudo-inverse of eq. 5.2 on the
//! actuated rows. `f` includes drag and the wind estimate.
//!
//! **Allocation** ([`allocate`]): the rotor thrusts are clamped to
//! [`RotorLimits`] with priority roll/pitch moment > yaw moment > collective thrust;
//! the result is always finite and within the limits.
//!
//! **Anti-windup**: every integrator is clamped (`|Ki int| <= *_integral_limit`)
//! and frozen on a step whose command was tilt-limited (outer) or saturated by the
//! allocation (inner and outer).
//!
//! Gains and how they were chosen: see `docs/controllers.md`.

use super::controller::{Controller, Observation};
use crate::error::{check_obs, CtrlError};
use nalgebra::{Matrix4, Vector3, Vector4};
use quad_dyn::{AnyReference, Input, Params, Quadrotor, Reference, RotorLimits, State, StateExt};

/// Tuning and limits of [`Ndi`]. Defaults are the tuned S1 values (`docs/controllers.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdiSettings {
    /// Position gain `Kp` per axis x, y, z (1/s^2). Default 48 (= 3 w^2, w = 4 rad/s).
    pub kp: Vector3<f64>,
    /// Velocity gain `Kv` per axis (1/s). Default 12 (= 3 w).
    pub kv: Vector3<f64>,
    /// Position integral gain `Ki` per axis (1/s^3). Default 64 (= w^3): with `Kp`, `Kv` a
    /// triple closed-loop pole at `-w = -4` rad/s per axis.
    pub ki: Vector3<f64>,
    /// Limit of the outer integral action `|Ki int e|` per axis (m/s^2). Default 20.
    pub integral_limit: f64,
    /// Largest position-correction speed `|(Kp / Kv) e_p|` per axis (m/s). Default 2.
    /// The outer law is written `Kv (v* + sat((Kp / Kv) e_p) - v)`, identical to
    /// eq. 5.9-5.11 while `|e_p| < max_correction_speed Kv / Kp` (0.5 m with the default
    /// gains), so large position errors are closed at bounded speed instead of by a
    /// saturated high-gain PD (which overshoots).
    pub max_correction_speed: f64,
    /// Attitude proportional gain per angle phi, theta, psi (1/s^2). Default (400, 400, 100):
    /// `w_i^2` with `w_i` = 20 rad/s on roll/pitch, 10 rad/s on yaw.
    pub att_kp: Vector3<f64>,
    /// Attitude rate gain per angle (1/s). Default (40, 40, 20): `2 w_i` (damping 1).
    pub att_kd: Vector3<f64>,
    /// Attitude integral gain per angle (1/s^3). Default (200, 200, 50): a slow integrator
    /// (pole near -0.5 rad/s) against model mismatch; the exact inversion itself leaves no bias.
    pub att_ki: Vector3<f64>,
    /// Limit of the inner integral action `|Ki_a int e|` per angle (rad/s^2). Default 20.
    pub att_integral_limit: f64,
    /// Largest tilt of the commanded thrust vector from vertical (rad), in (0, 1.4]. Default 1.2.
    pub max_tilt: f64,
    /// Smallest vertical component of the commanded force, as a fraction of `m g`, in (0, 1]. Default 0.1.
    pub min_vertical_force: f64,
    /// Rotor limits the allocation respects. Default: [`RotorLimits::default`] (S1's plant limits).
    pub limits: RotorLimits,
    /// Control period (s), the integrators' step. Default 0.02 (50 Hz).
    pub dt: f64,
}

impl Default for NdiSettings {
    fn default() -> Self {
        Self {
            kp: Vector3::repeat(48.0),
            kv: Vector3::repeat(12.0),
            ki: Vector3::repeat(64.0),
            integral_limit: 20.0,
            max_correction_speed: 2.0,
            att_kp: Vector3::new(400.0, 400.0, 100.0),
            att_kd: Vector3::new(40.0, 40.0, 20.0),
            att_ki: Vector3::new(200.0, 200.0, 50.0),
            att_integral_limit: 20.0,
            max_tilt: 1.2,
            min_vertical_force: 0.1,
            limits: RotorLimits::default(),
            dt: 0.02,
        }
    }
}

fn invalid(name: &'static str, reason: &'static str) -> CtrlError {
    CtrlError::InvalidSetting { name, reason }
}

fn nonneg3(name: &'static str, v: &Vector3<f64>) -> Result<(), CtrlError> {
    if v.iter().all(|g| g.is_finite() && *g >= 0.0) {
        Ok(())
    } else {
        Err(invalid(name, "every entry must be finite and >= 0"))
    }
}

fn pos3(name: &'static str, v: &Vector3<f64>) -> Result<(), CtrlError> {
    if v.iter().all(|g| g.is_finite() && *g > 0.0) {
        Ok(())
    } else {
        Err(invalid(name, "every entry must be finite and > 0"))
    }
}

impl NdiSettings {
    /// Check every setting: `kp, kv, att_kp, att_kd` finite and > 0; `ki, att_ki`
    /// finite and >= 0; integral limits finite and >= 0; `max_tilt` in (0, 1.4];
    /// `min_vertical_force` in (0, 1]; limits valid; `dt` finite and > 0.
    pub fn validate(&self) -> Result<(), CtrlError> {
        pos3("kp", &self.kp)?;
        pos3("kv", &self.kv)?;
        nonneg3("ki", &self.ki)?;
        pos3("att_kp", &self.att_kp)?;
        pos3("att_kd", &self.att_kd)?;
        nonneg3("att_ki", &self.att_ki)?;
        for (name, v) in [
            ("integral_limit", self.integral_limit),
            ("max_correction_speed", self.max_correction_speed),
            ("att_integral_limit", self.att_integral_limit),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(name, "must be finite and >= 0"));
            }
        }
        if !(self.max_tilt > 0.0 && self.max_tilt <= 1.4) {
            return Err(invalid("max_tilt", "must be in (0, 1.4] rad"));
        }
        if !(self.min_vertical_force > 0.0 && self.min_vertical_force <= 1.0) {
            return Err(invalid("min_vertical_force", "must be in (0, 1]"));
        }
        self.limits.validate()?;
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid("dt", "must be finite and > 0"));
        }
        Ok(())
    }
}

/// What one NDI step computed, for inspection and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NdiInternals {
    /// Desired inertial acceleration `a_d` of the outer loop (m/s^2), before the tilt limit.
    pub accel_des: Vector3<f64>,
    /// Commanded force vector `F` after the tilt limit (N, inertial).
    pub force_des: Vector3<f64>,
    /// Attitude reference `[phi*, theta*, psi*]` (rad).
    pub attitude_ref: Vector3<f64>,
    /// Pseudo-control `v = [vz', phi'', theta'', psi'']` (m/s^2, rad/s^2).
    pub pseudo_control: Vector4<f64>,
    /// Wrench `[T, Mx, My, Mz]` of the exact inversion, before allocation (N, N m).
    pub wrench_unsat: Vector4<f64>,
    /// True if the force vector was tilt- or vertical-limited.
    pub tilt_limited: bool,
    /// True if the allocation had to clamp (the command differs from the exact inversion).
    pub saturated: bool,
    /// True if the inversion was singular or non-finite and the hover fallback was used.
    pub fallback: bool,
}

impl Default for NdiInternals {
    fn default() -> Self {
        Self {
            accel_des: Vector3::zeros(),
            force_des: Vector3::zeros(),
            attitude_ref: Vector3::zeros(),
            pseudo_control: Vector4::zeros(),
            wrench_unsat: Vector4::zeros(),
            tilt_limited: false,
            saturated: false,
            fallback: false,
        }
    }
}

/// The NDI controller (report ch. 5). Uses the true state (`obs.state`).
#[derive(Debug, Clone)]
pub struct Ndi {
    model: Quadrotor,
    reference: AnyReference,
    settings: NdiSettings,
    thrust_min: f64,
    thrust_max: f64,
    int_pos: Vector3<f64>,
    int_att: Vector3<f64>,
    last: NdiInternals,
    fallbacks: u64,
}

/// Wrap an angle to `(-pi, pi]` (rad).
#[inline]
fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let mut r = a % two_pi;
    if r > core::f64::consts::PI {
        r -= two_pi;
    } else if r <= -core::f64::consts::PI {
        r += two_pi;
    }
    r
}

/// Clamp each entry of `v` to `[-lim, lim]`.
#[inline]
fn clamp3(v: &Vector3<f64>, lim: f64) -> Vector3<f64> {
    v.map(|a| a.clamp(-lim, lim))
}

/// Integrator state that keeps `|k_i * i| <= limit` (entries with `k_i = 0` are held at 0).
#[inline]
fn clamp_integral(i: &Vector3<f64>, ki: &Vector3<f64>, limit: f64) -> Vector3<f64> {
    Vector3::from_fn(|r, _| {
        if ki[r] > 0.0 {
            let m = limit / ki[r];
            i[r].clamp(-m, m)
        } else {
            0.0
        }
    })
}

/// `v` limited to `[lo, hi]` without panicking when rounding makes `lo > hi` (gives `hi`).
#[inline]
fn clampf(v: f64, lo: f64, hi: f64) -> f64 {
    v.max(lo).min(hi)
}

/// Rotor thrusts for a wrench `[T, Mx, My, Mz]` within `[fmin, fmax]` per rotor, with
/// priority roll/pitch moment > yaw moment > collective thrust. Returns the thrusts
/// and whether anything had to be clamped.
///
/// With the plus layout of [`quad_dyn::Mixer`], rotors 1 and 3 carry the pitch
/// moment `My = l (f3 - f1)`, rotors 2 and 4 the roll moment `Mx = l (f4 - f2)`; the
/// pair means `c13, c24` carry the thrust `T = 2 (c13 + c24)` and the yaw moment
/// `Mz = 2 k (c24 - c13)`, `k = Km / Kf`. So: (1) each half-difference is clamped to
/// `(fmax - fmin) / 2`; (2) the yaw split `c24 - c13` is clamped to what the pair
/// means allow given those differences; (3) `T` is clamped to what is left. Each step
/// is exact when no clamp is active, so a feasible wrench is reproduced exactly.
///
/// Why yaw before thrust: with thrust first, a sustained maximum-thrust demand (a
/// large climb error) leaves the yaw axis no authority at all, and the pair means are
/// then forced to values whose difference has an arbitrary sign; in the tilted-start
/// test that spun the vehicle up to 15 rad/s. Yaw before thrust costs at most the
/// collective margin the (small, in S1 zero-reference) yaw demand needs.
/// Non-finite wrench entries are treated as 0 (callers check finiteness first).
pub fn allocate(p: &Params, fmin: f64, fmax: f64, w: &Vector4<f64>) -> (Input, bool) {
    let l = p.arm;
    let k = p.yaw_ratio();
    let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
    let half = 0.5 * (fmax - fmin);
    let mut sat = !w.iter().all(|v| v.is_finite());
    // (1) roll/pitch half-differences
    let d24_des = fin(w[1]) / (2.0 * l);
    let d13_des = fin(w[2]) / (2.0 * l);
    let d24 = clampf(d24_des, -half, half);
    let d13 = clampf(d13_des, -half, half);
    sat |= d24 != d24_des || d13 != d13_des;
    // feasible pair means
    let (lo24, hi24) = (fmin + d24.abs(), fmax - d24.abs());
    let (lo13, hi13) = (fmin + d13.abs(), fmax - d13.abs());
    // (2) yaw: delta = c24 - c13 = Mz / (2 k)
    let delta_des = if k > 0.0 { fin(w[3]) / (2.0 * k) } else { 0.0 };
    let delta = clampf(delta_des, lo24 - hi13, hi24 - lo13);
    sat |= delta != delta_des;
    // (3) collective: c13 = (T/2 - delta) / 2 within what keeps both pairs feasible
    let c13_des = 0.5 * (0.5 * fin(w[0]) - delta);
    let c13 = clampf(c13_des, lo13.max(lo24 - delta), hi13.min(hi24 - delta));
    sat |= (c13 - c13_des).abs() > 1e-12 * (1.0 + c13_des.abs());
    let c24 = c13 + delta;
    let u = Input::new(
        clampf(c13 - d13, fmin, fmax),
        clampf(c24 - d24, fmin, fmax),
        clampf(c13 + d13, fmin, fmax),
        clampf(c24 + d24, fmin, fmax),
    );
    (u, sat)
}

impl Ndi {
    /// Build the controller; fails if the settings are invalid.
    pub fn new(
        model: Quadrotor,
        reference: AnyReference,
        settings: NdiSettings,
    ) -> Result<Self, CtrlError> {
        settings.validate()?;
        let p = model.params();
        Ok(Self {
            thrust_min: settings.limits.thrust_min(p),
            thrust_max: settings.limits.thrust_max(p),
            model,
            reference,
            settings,
            int_pos: Vector3::zeros(),
            int_att: Vector3::zeros(),
            last: NdiInternals::default(),
            fallbacks: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NdiSettings {
        &self.settings
    }

    /// The model used for the inversion.
    pub fn model(&self) -> &Quadrotor {
        &self.model
    }

    /// What the last step computed.
    pub fn last_internals(&self) -> &NdiInternals {
        &self.last
    }

    /// The NDI law on a state estimate `x` with an estimated external force
    /// `wind_est` (N, inertial) compensated, at time `t` (s). Advances the
    /// integrators by one control period. Returns rotor thrusts (N) within the
    /// limits; fails only if `x` or `wind_est` is non-finite.
    pub fn command(
        &mut self,
        t: f64,
        x: &State,
        wind_est: &Vector3<f64>,
    ) -> Result<Input, CtrlError> {
        check_obs("state", x.as_slice())?;
        check_obs("wind estimate", wind_est.as_slice())?;
        if !t.is_finite() {
            return Err(CtrlError::NonFiniteObservation { what: "time" });
        }
        let s = self.settings;
        let p = *self.model.params();
        let r = self.reference.sample(t);
        let pos = x.position();
        let vel = x.velocity();
        let eul = x.euler();
        let rates = x.euler_rates();

        // Outer loop, eq. 5.9-5.11 plus integral.
        let e_p = r.pos - pos;
        let e_v = r.vel - vel;
        let v_corr = Vector3::from_fn(|i, _| {
            (s.kp[i] / s.kv[i] * e_p[i]).clamp(-s.max_correction_speed, s.max_correction_speed)
        });
        let a_d = r.acc + s.kv.component_mul(&(e_v + v_corr)) + s.ki.component_mul(&self.int_pos);

        // Force vector, exact inversion of eq. 2.28.
        let mut f = (a_d + Vector3::new(0.0, 0.0, p.g)) * p.mass + vel * p.drag - wind_est;
        let mut tilt_limited = false;
        let fz_min = s.min_vertical_force * p.mass * p.g;
        if f[2] < fz_min {
            f[2] = fz_min;
            tilt_limited = true;
        }
        let h = (f[0] * f[0] + f[1] * f[1]).sqrt();
        let h_max = f[2] * s.max_tilt.tan();
        if h > h_max {
            let k = h_max / h;
            f[0] *= k;
            f[1] *= k;
            tilt_limited = true;
        }
        let b = f / f.norm();
        let (sp, cp) = r.yaw.sin_cos();
        let phi_ref = (b[0] * sp - b[1] * cp).clamp(-1.0, 1.0).asin();
        let theta_ref = (b[0] * cp + b[1] * sp).atan2(b[2]);
        let att_ref = Vector3::new(phi_ref, theta_ref, r.yaw);

        // Inner loop: pseudo-control on z (through F_z) and the Euler angles.
        let mut e_att = att_ref - eul;
        e_att[2] = wrap_angle(e_att[2]);
        let v_eta = s.att_kp.component_mul(&e_att) - s.att_kd.component_mul(&rates)
            + s.att_ki.component_mul(&self.int_att);

        // Exact inversion on the actuated rows, eq. 5.2.
        let fx = self.model.drift(x, wind_est);
        let g = self.model.input_matrix(x);
        let v = Vector4::new(f[2] / p.mass + fx[5], v_eta[0], v_eta[1], v_eta[2]);
        let f4 = Vector4::new(fx[5], fx[9], fx[10], fx[11]);
        let mut g4 = Matrix4::zeros();
        for (row, src) in [5usize, 9, 10, 11].into_iter().enumerate() {
            g4.set_row(row, &g.row(src));
        }
        let u_exact = g4.lu().solve(&(v - f4));
        let mixer = self.model.mixer();
        let (u, saturated, fallback, w) = match u_exact {
            Some(u_ex) if u_ex.iter().all(|a| a.is_finite()) => {
                let w = mixer.wrench(&u_ex);
                let (u, sat) = allocate(&p, self.thrust_min, self.thrust_max, &w);
                (u, sat, false, w)
            }
            _ => {
                // Singular or non-finite inversion (gimbal lock): hold level thrust, no moments.
                let w = Vector4::new(p.mass * p.g, 0.0, 0.0, 0.0);
                let (u, _) = allocate(&p, self.thrust_min, self.thrust_max, &w);
                (u, true, true, w)
            }
        };
        if fallback {
            self.fallbacks += 1;
        }

        // Integrators with anti-windup: clamp, and freeze when the command was limited.
        if !(saturated || tilt_limited) {
            self.int_pos = clamp_integral(&(self.int_pos + e_p * s.dt), &s.ki, s.integral_limit);
        }
        if !saturated {
            self.int_att = clamp_integral(
                &(self.int_att + clamp3(&e_att, 1.0) * s.dt),
                &s.att_ki,
                s.att_integral_limit,
            );
        }

        self.last = NdiInternals {
            accel_des: a_d,
            force_des: f,
            attitude_ref: att_ref,
            pseudo_control: v,
            wrench_unsat: w,
            tilt_limited,
            saturated,
            fallback,
        };
        debug_assert!(u.iter().all(|a| a.is_finite()));
        Ok(u)
    }

    /// Forget the integrators and the fallback count.
    pub fn reset_state(&mut self) {
        self.int_pos = Vector3::zeros();
        self.int_att = Vector3::zeros();
        self.last = NdiInternals::default();
        self.fallbacks = 0;
    }
}

impl Controller for Ndi {
    fn name(&self) -> &'static str {
        "ndi"
    }

    /// NDI on the true state `obs.state`, no wind compensation.
    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        self.command(t, &obs.state, &Vector3::zeros())
    }

    fn reset(&mut self) {
        self.reset_state();
    }

    fn fallback_count(&self) -> u64 {
        self.fallbacks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn allocation_reproduces_feasible_wrench() {
        let p = Params::default();
        let model = Quadrotor::new(p).unwrap();
        let lim = RotorLimits::default();
        let (lo, hi) = (lim.thrust_min(&p), lim.thrust_max(&p));
        let w = Vector4::new(5.0, 0.05, -0.08, 0.1);
        let (u, sat) = allocate(&p, lo, hi, &w);
        assert!(!sat);
        assert!((model.mixer().wrench(&u) - w).norm() < 1e-12);
    }

    #[test]
    fn allocation_keeps_roll_pitch_then_yaw() {
        let p = Params::default();
        let model = Quadrotor::new(p).unwrap();
        let lim = RotorLimits::default();
        let (lo, hi) = (lim.thrust_min(&p), lim.thrust_max(&p));
        // huge yaw demand: roll and pitch survive, yaw is reduced to its maximum
        let w = Vector4::new(6.0, 0.1, -0.1, 50.0);
        let (u, sat) = allocate(&p, lo, hi, &w);
        assert!(sat);
        assert!(u.iter().all(|f| *f >= lo && *f <= hi));
        let got = model.mixer().wrench(&u);
        assert!((got[1] - w[1]).abs() < 1e-12 && (got[2] - w[2]).abs() < 1e-12);
        assert!(got[3] > 0.0 && got[3] < w[3]);
        // maximum thrust demand with a small yaw demand: yaw kept exactly, thrust reduced
        let w = Vector4::new(100.0, 0.1, -0.1, -0.2);
        let (u, sat) = allocate(&p, lo, hi, &w);
        assert!(sat);
        let got = model.mixer().wrench(&u);
        assert!((got.fixed_rows::<3>(1) - w.fixed_rows::<3>(1)).norm() < 1e-12);
        assert!(got[0] < w[0] && got[0] > 2.5 * p.mass * p.g);
        // non-finite wrench still gives finite thrusts within limits
        let (u, sat) = allocate(&p, lo, hi, &Vector4::new(f64::NAN, 0.0, f64::INFINITY, 0.0));
        assert!(sat);
        assert!(u.iter().all(|f| f.is_finite() && *f >= lo && *f <= hi));
    }

    #[test]
    fn wrap() {
        assert!((wrap_angle(3.0 * core::f64::consts::PI) - core::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
    }
}
