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
//! `F` is limited with **priority to altitude** (thrust along body z holds the vehicle
//! up first): its vertical part is kept in `[min_vertical_force m g, T_max]` (`T_max` the
//! four rotors' maximum thrust), then its horizontal part is scaled down to
//! `|F_h| <= min(F_z tan(max_tilt), sqrt(T_max^2 - F_z^2))`, so the commanded tilt
//! stays within `max_tilt` ([`crate::control::envelope`]) and the thrust within reach.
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
//! v_eta = Kd_a (sat(Kp_a / Kd_a (eta* - eta), [max_rate, max_rate, max_yaw_rate]) - eta')
//!         + Ki_a int (eta* - eta) dt
//! ```
//!
//! identical to the PD `Kp_a (eta* - eta) - Kd_a eta'` while the rate it asks for,
//! `(Kp_a / Kd_a) (eta* - eta)`, is within `max_rate` (rad/s); beyond, large attitude
//! errors are closed at that rate instead of by a saturated high-gain PD. With
//! [`NdiSettings::attitude_feedforward`] the rate and acceleration of the attitude the
//! reference's own force asks for are added (`+ eta'_ff` inside the saturation,
//! `+ eta''_ff` outside), so the attitude follows the reference's manoeuvre without
//! the PD's lag; zero at a hover point.
//!
//! and the rows `vz, phidot, thetadot, psidot` of `x' = f(x) + g(x) u`
//! ([`Quadrotor::drift`], [`Quadrotor::input_matrix`]) form an invertible 4x4 map
//! `G4`; `u = G4^{-1} (v - f4)` is exactly the pseudo-inverse of eq. 5.2 on the
//! actuated rows. `f` includes drag and the wind estimate.
//!
//! **Allocation** ([`super::allocation::allocate`]): the rotor thrusts are clamped to
//! [`RotorLimits`] with priority roll/pitch moment > yaw moment > collective thrust;
//! the result is always finite and within the limits.
//!
//! **Anti-windup**: every integrator is clamped (`|Ki int| <= *_integral_limit`)
//! and frozen on a step whose command was tilt-limited (outer) or saturated by the
//! allocation or rate-limited (inner and outer); an axis whose position error is closed at
//! `max_correction_speed` does not integrate it (the integral is for steady errors).
//!
//! Gains and how they were chosen: see `docs/controllers.md`.

mod feedforward;
mod settings;

pub use settings::NdiSettings;

use super::allocation::allocate;
use super::controller::{Controller, Observation};
use super::envelope::EnvelopeState;
use super::heading::wrap_angle;
use super::setpoint::{Setpoint, DEFAULT_SETPOINT_ROWS, SETPOINT_COLUMNS};
use crate::error::{check_obs, CtrlError};
use nalgebra::{Matrix4, Vector3, Vector4};
#[cfg(doc)]
use quad_dyn::RotorLimits;
use quad_dyn::{AnyReference, Input, Quadrotor, Reference, State, StateExt};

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
    reference: Setpoint,
    settings: NdiSettings,
    thrust_min: f64,
    thrust_max: f64,
    int_pos: Vector3<f64>,
    int_att: Vector3<f64>,
    /// State of the feedback-acceleration low-pass (m/s^2), `None` before the first step.
    accel_filtered: Option<Vector3<f64>>,
    last: NdiInternals,
    fallbacks: u64,
    envelope: EnvelopeState,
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
            reference: Setpoint::new(reference, settings.dt, DEFAULT_SETPOINT_ROWS),
            settings,
            int_pos: Vector3::zeros(),
            int_att: Vector3::zeros(),
            accel_filtered: None,
            last: NdiInternals::default(),
            fallbacks: 0,
            envelope: EnvelopeState::NotRun,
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

    /// The reference tracked (built-in or set at run time).
    pub fn reference(&self) -> &Setpoint {
        &self.reference
    }

    /// Hold `position` (m), yaw 0 ([`Setpoint::set_hover`]).
    pub fn set_hover(&mut self, position: &Vector3<f64>) -> Result<(), CtrlError> {
        self.reference.set_hover(position)
    }

    /// Track setpoint rows `[x y z vx vy vz yaw]` ([`Setpoint::set_reference`]).
    pub fn set_reference(&mut self, rows: &[[f64; SETPOINT_COLUMNS]]) -> Result<(), CtrlError> {
        self.reference.set_reference(rows)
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
        self.command_with_wind_rate(t, x, wind_est, &Vector3::zeros())
    }

    /// [`Ndi::command`] with the estimated rate of the external force `wind_rate`
    /// (N/s, inertial) fed forward into the attitude
    /// ([`NdiSettings::attitude_feedforward`]: the force the reference asks for at
    /// `t +- dt` holds `wind_est +- wind_rate dt`). Fails only on non-finite data.
    pub fn command_with_wind_rate(
        &mut self,
        t: f64,
        x: &State,
        wind_est: &Vector3<f64>,
        wind_rate: &Vector3<f64>,
    ) -> Result<Input, CtrlError> {
        check_obs("state", x.as_slice())?;
        check_obs("wind estimate", wind_est.as_slice())?;
        check_obs("wind rate estimate", wind_rate.as_slice())?;
        if !t.is_finite() {
            return Err(CtrlError::NonFiniteObservation { what: "time" });
        }
        let s = self.settings;
        let p = *self.model.params();
        self.reference.begin_step(t);
        let r = self.reference.sample(t);
        self.envelope = EnvelopeState::of(x, s.max_tilt, s.max_rate);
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
        let a_fb = s.kv.component_mul(&(e_v + v_corr)) + s.ki.component_mul(&self.int_pos);
        let a_fb = if s.accel_filter_hz > 0.0 {
            // first-order low-pass of the feedback acceleration (the feed-forward r.acc
            // is exact and passes unfiltered)
            let alpha = 1.0 - (-2.0 * core::f64::consts::PI * s.accel_filter_hz * s.dt).exp();
            let f = match self.accel_filtered {
                Some(prev) => prev + (a_fb - prev) * alpha,
                None => a_fb,
            };
            self.accel_filtered = Some(f);
            f
        } else {
            a_fb
        };
        let a_d = r.acc + a_fb;

        // Force vector, exact inversion of eq. 2.28.
        let mut f = (a_d + Vector3::new(0.0, 0.0, p.g)) * p.mass + vel * p.drag - wind_est;
        // Priority to altitude: the vertical part first, within [fz_min, T_max]; the
        // horizontal part then gets what the tilt cone and the thrust magnitude leave.
        let mut tilt_limited = false;
        let fz_min = s.min_vertical_force * p.mass * p.g;
        let t_max = 4.0 * self.thrust_max;
        if f[2] < fz_min {
            f[2] = fz_min;
            tilt_limited = true;
        } else if f[2] > t_max {
            f[2] = t_max;
            tilt_limited = true;
        }
        let h = (f[0] * f[0] + f[1] * f[1]).sqrt();
        let h_max = (f[2] * s.max_tilt.tan()).min((t_max * t_max - f[2] * f[2]).max(0.0).sqrt());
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
        let (rate_ff, accel_ff) = if s.attitude_feedforward && !tilt_limited {
            self.attitude_feedforward(t, wind_est, wind_rate)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };

        // Inner loop: pseudo-control on z (through F_z) and the Euler angles.
        let mut e_att = att_ref - eul;
        e_att[2] = wrap_angle(e_att[2]);
        let rate_des = s.att_kp.component_div(&s.att_kd).component_mul(&e_att) + rate_ff;
        let rate_cmd = Vector3::new(
            rate_des[0].clamp(-s.max_rate, s.max_rate),
            rate_des[1].clamp(-s.max_rate, s.max_rate),
            rate_des[2].clamp(-s.max_yaw_rate, s.max_yaw_rate),
        );
        let rate_limited = rate_cmd != rate_des;
        let accel_ff = if rate_limited {
            Vector3::zeros()
        } else {
            accel_ff
        };
        let v_eta = s.att_kd.component_mul(&(rate_cmd - rates))
            + s.att_ki.component_mul(&self.int_att)
            + accel_ff;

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
        if !(saturated || tilt_limited || rate_limited) {
            // an axis closing a large error at the correction-speed limit does not integrate
            let e_int = Vector3::from_fn(|i, _| {
                if (s.kp[i] / s.kv[i] * e_p[i]).abs() < s.max_correction_speed {
                    e_p[i]
                } else {
                    0.0
                }
            });
            self.int_pos = clamp_integral(&(self.int_pos + e_int * s.dt), &s.ki, s.integral_limit);
        }
        if !(saturated || rate_limited) {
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
        self.accel_filtered = None;
        self.last = NdiInternals::default();
        self.fallbacks = 0;
        self.envelope = EnvelopeState::NotRun;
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

    fn envelope(&self) -> EnvelopeState {
        self.envelope
    }
}
