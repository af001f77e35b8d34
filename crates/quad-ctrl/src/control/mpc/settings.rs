//! Settings of the MPC: horizon, weights, constraints and QP-solver options.

use super::fast::FastSettings;
use super::state_rows::VzBound;
#[cfg(doc)]
use crate::control::envelope::DEFAULT_MAX_RATE;
use crate::control::envelope::{
    validate_max_rate, validate_max_tilt, DEFAULT_MAX_TILT, DEFAULT_MAX_YAW_RATE,
};
use crate::control::lqr::validate_lq;
pub use crate::control::lqr::{REPORT_Q, REPORT_R};
use crate::error::CtrlError;
use quad_dyn::{RotorLimits, NU, NX};

/// The MPC's default envelope vertical-speed bound (m/s), [`MpcSettings::max_vertical_speed`].
pub const DEFAULT_MAX_VERTICAL_SPEED: f64 = 5.0;

/// The MPC's default roll and pitch rate limit (rad/s), [`MpcSettings::max_rate`].
pub const MPC_DEFAULT_MAX_RATE: f64 = 5.0;

/// Every setting of [`super::Mpc`], with the report's values as defaults.
///
/// The QP objective minimised each step is (report eq. 4.25 in sparse form)
/// ```text
/// sum_{k=1}^{N-1} 1/2 |x_k - r_k|^2_Q + sum_{k=0}^{N-1} 1/2 |u_k - u_hover|^2_R
///   + 1/2 |x_N - r_N|^2_P + soft_penalty * sum_{k=1}^{N} sigma_k
/// ```
/// with `P` the DARE solution for `(Ad, Bd, Q, R)` and `sigma_k >= 0` the slack of the
/// soft vertical-speed bound `|vz_k| <= vz_max + sigma_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Prediction horizon `N` (steps). Default 50 (1 s at 20 ms).
    pub horizon: usize,
    /// Prediction step = control period (s), the zero-order-hold step of the model. Default 0.02.
    pub dt: f64,
    /// Diagonal of the state weight `Q` (report eq. 4.30, units 1/state-unit^2).
    /// Default `[100, 100, 50, 5, 5, 5, 15, 15, 15, 1, 1, 1]`. Every entry finite and >= 0.
    pub q: [f64; NX],
    /// Diagonal of the input weight `R` on `u - u_hover` (1/N^2, report eq. 4.31).
    /// Default `1e-3` each. Every entry finite and > 0.
    pub r: [f64; NU],
    /// Include the vertical-speed bound (report Table 4.2 configuration). `false` gives
    /// the control-constraints-only configuration (Table 4.1). Default true.
    pub state_constraints: bool,
    /// Bound on `|vz|` at every predicted step (m/s), report eq. 4.27. Default 1.5.
    pub vz_max: f64,
    /// Soft vertical-speed bound (exact-penalty slack, the QP is always feasible).
    /// `false` makes it hard (the QP can be infeasible, then the fallback applies). Default true.
    pub vz_soft: bool,
    /// Exact-penalty weight on the vz slack (cost units per m/s of violation, summed over the
    /// horizon). Must exceed the largest multiplier of the hard bound for the soft QP to
    /// return the hard solution whenever that is feasible. Default 1e4; see `docs/mpc.md`.
    pub soft_penalty: f64,
    /// Rotor thrust limits, hard in every predicted step (the plant's, eq. 4.29).
    pub limits: RotorLimits,
    /// Write the QP relative to the current reference position (exact: positions are pure
    /// integrators in the hover model). Keeps the linear cost terms small. Default true.
    pub relative_to_reference: bool,
    /// QP solver tolerance used for Clarabel's `tol_gap_abs`, `tol_gap_rel` and `tol_feas` (-).
    /// Default 1e-11 (Clarabel's 1e-8 leaves first-move errors up to 1e-4 relative; see
    /// `docs/mpc.md`).
    pub tol: f64,
    /// Clarabel's `tol_ktratio` (-). Default 1e-6.
    pub tol_ktratio: f64,
    /// Iterative refinement of the KKT solves in Clarabel. Default false (measured: no
    /// accuracy gain on this QP at tol 1e-10, 2-3x the solve time).
    pub iterative_refinement: bool,
    /// Clarabel's maximum number of interior-point iterations. Default 100.
    pub max_iter: u32,
    /// Wall-clock deadline of one step (s), from the start of [`super::Mpc::control`]:
    /// infinity (default, deterministic runs) for none, otherwise finite and > 0. When
    /// set, every step returns within the deadline plus a small overhead (at most one
    /// unit of work, see [`MpcSettings::max_work`], plus the final bookkeeping;
    /// docs/fastpath.md "Deadline") with the best plan it has: the certified plan when it
    /// finished, else the shifted previous plan or the saturated LQR move with status
    /// [`super::MpcStatus::Deadline`]. Clarabel, when it is called, gets the time left as
    /// its time limit. Replaces the option `time_limit` (an alias of `deadline` in the
    /// string options and in Python; giving both is an error).
    pub deadline: f64,
    /// Deterministic work budget of one step, for tests and replay: at most this many
    /// units, one unit being one factorization of the fast path's active-set solve, one
    /// ADMM iteration or one Clarabel iteration. 0 (default) for none. When it runs out
    /// the step answers as on a deadline, with status [`super::MpcStatus::WorkBudget`].
    pub max_work: u64,
    /// Consecutive steps a step without a plan of its own (deadline, work budget, a failed
    /// solve) may apply the previous plan shifted, open loop from the state it was planned
    /// at; after that the saturated LQR move (the envelope form) closes the loop until a
    /// plan is certified again. Default [`DEFAULT_MAX_SHIFT`]; 0 never shifts; any value
    /// from `N - 1` up shifts the whole plan (the behaviour before session 7, and of
    /// [`MpcSettings::report`]).
    pub max_shift: usize,
    /// Answer from the certified fast path ([`super::fast`]) when it can, with
    /// Clarabel behind it. Default true; false uses Clarabel on every step.
    pub fast_path: bool,
    /// Fast-path settings (active-set size, corrections, KKT tolerances).
    pub fast: FastSettings,
    /// Soft tilt bounds over the horizon (exact penalty [`MpcSettings::envelope_penalty`]
    /// per rad), in both configurations of `state_constraints`: the tilt cone
    /// `acos(cos phi cos theta) <= T = max_tilt` in the (phi, theta) plane, linearized as
    /// the octagon inscribed in it, with vertices on the cone at the axes `(+-T, 0)`,
    /// `(0, +-T)` and the diagonals `(+-d, +-d)`, `cos^2 d = cos T` (the set is convex, so
    /// the octagon lies inside it). Its eight facets are the four two-sided rows
    /// `|d phi +- (T - d) theta| <= d T`, `|(T - d) phi +- d theta| <= d T`. Default true;
    /// false gives the report's QPs (Tables 4.1 and 4.2).
    pub tilt_constraints: bool,
    /// Tilt limit (rad), in `(0, 1.24]`. Default [`DEFAULT_MAX_TILT`] = 1.15
    /// ([`crate::control::envelope`]).
    pub max_tilt: f64,
    /// Soft bounds `|phidot|, |thetadot| <= max_rate` and `|psidot| <= max_yaw_rate` over
    /// the horizon (exact penalty [`MpcSettings::envelope_penalty`] per rad/s). Default true.
    pub rate_constraints: bool,
    /// Roll and pitch rate limit of the prediction (rad/s), finite and > 0. Default 5, below
    /// NDI's [`DEFAULT_MAX_RATE`] = 8: at 8 the plan from a hard start spins the vehicle up
    /// to the limit, and at the attitudes it then reaches the hover-linear prediction no
    /// longer describes the vehicle (48 seeded envelope starts at N = 50: 94 % recovered
    /// at 8, 100 % at 5; docs/mpc.md). S1 stays below 1 rad/s.
    pub max_rate: f64,
    /// Yaw rate limit of the prediction (rad/s), finite and > 0. Default
    /// [`DEFAULT_MAX_YAW_RATE`] = 3 (as NDI's): a hard start's plan otherwise lets the yaw
    /// rate run (no row bounds it) and the tilted vehicle's body rate passes the
    /// supervision's limit (measured, docs/mpc.md).
    pub max_yaw_rate: f64,
    /// Envelope bound on the vertical speed of the prediction (m/s), soft with the
    /// penalty [`MpcSettings::envelope_penalty`], used when the report's vz bound is off
    /// (`state_constraints = false`, Table 4.1's configuration); with the vz bound on,
    /// `vz_max` governs. The hover-linear model gives the vehicle `g` of horizontal
    /// acceleration per rad of tilt whatever its collective; a plan that descends fast
    /// holds the collective far below hover, and the tilted vehicle then has little of
    /// the horizontal authority the plan counts on (measured on an envelope start that
    /// fell 25 m at 10 m/s, tilted at `max_tilt` with a collective of 5 % of hover, and
    /// was lost: docs/mpc.md). Infinity turns it off; otherwise finite and >= 2 m/s.
    /// Default 5 (the envelope's largest start velocity offset).
    pub max_vertical_speed: f64,
    /// Exact-penalty weight of the tilt and rate bounds (cost units per rad or rad/s of
    /// violation, per predicted step). Default 1e6: with the report's weights and position
    /// errors of a few metres the multipliers of the hard bounds reach the order of 1e5,
    /// and a smaller penalty lets the plan lean past the limit (measured, docs/mpc.md).
    pub envelope_penalty: f64,
    /// Write the horizontal states and the reference preview in the current heading
    /// frame and wrap the yaw error ([`crate::control::heading`]): the yaw-0 hover model
    /// is then exact at any heading. Default true.
    pub heading_frame: bool,
    /// Largest position error the QP sees (m): a larger offset from the reference is
    /// closed by a reference moved to within this distance of the vehicle (a reference
    /// governor), so the hover-linear prediction is not asked for a manoeuvre it cannot
    /// describe. Infinity turns it off. Default 3 (docs/mpc.md).
    pub max_position_error: f64,
    /// Realize the moments of the applied move at the real attitude: the Euler
    /// accelerations they ask for in the hover model are given exactly
    /// ([`crate::control::attitude`]); the QP itself is unchanged. Default true.
    pub exact_attitude: bool,
    /// Largest yaw error the QP sees in the heading frame (rad): a larger heading error
    /// is closed by a reference yaw this far from the current heading, so the
    /// prediction, written in a frame fixed at the current heading, is not asked for a
    /// large turn. Default 0.5 (docs/mpc.md).
    pub max_yaw_error: f64,
    /// Divide the collective thrust of the applied move by `cos phi cos theta` (floored at
    /// `cos max_tilt`), so the vehicle does not sink when tilted; the QP itself is
    /// unchanged. Default true.
    pub tilt_compensation: bool,
    /// Offset-free MPC: predict with a constant external force `d` (N) held over the
    /// horizon, `x_{k+1} = Ad x_k + Bd du_k + Ed d`, `d` estimated at every
    /// [`Controller::step`](crate::Controller::step) by the wind UKF
    /// ([`crate::estimation::WindUkf`], default settings at this `dt`) from the
    /// observation's measurement and last input. Default false (the report's MPC, with no
    /// disturbance model). [`super::Mpc::set_disturbance`] sets `d` by hand instead.
    pub offset_free: bool,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            horizon: 50,
            dt: 0.02,
            q: REPORT_Q,
            r: REPORT_R,
            state_constraints: true,
            vz_max: 1.5,
            vz_soft: true,
            soft_penalty: 1e4,
            limits: RotorLimits::default(),
            relative_to_reference: true,
            tol: 1e-11,
            tol_ktratio: 1e-6,
            iterative_refinement: false,
            max_iter: 100,
            deadline: f64::INFINITY,
            max_work: 0,
            max_shift: DEFAULT_MAX_SHIFT,
            fast_path: true,
            fast: FastSettings::default(),
            offset_free: false,
            tilt_constraints: true,
            max_tilt: DEFAULT_MAX_TILT,
            rate_constraints: true,
            max_rate: MPC_DEFAULT_MAX_RATE,
            max_yaw_rate: DEFAULT_MAX_YAW_RATE,
            envelope_penalty: 1e6,
            max_vertical_speed: DEFAULT_MAX_VERTICAL_SPEED,
            heading_frame: true,
            max_position_error: 3.0,
            tilt_compensation: true,
            exact_attitude: true,
            max_yaw_error: 0.5,
        }
    }
}

fn bad(name: &'static str, reason: &'static str) -> CtrlError {
    CtrlError::InvalidSetting { name, reason }
}

/// Default [`MpcSettings::max_shift`] (steps): measured on the envelope study under a
/// work budget (docs/fastpath.md, "How long a plan is shifted").
pub const DEFAULT_MAX_SHIFT: usize = 4;

/// Largest [`MpcSettings::max_work`] accepted (units of work per step).
pub const MAX_WORK: u64 = 1_000_000_000_000;

/// Largest horizon accepted (steps); beyond it the setup cost is not reasonable.
pub const MAX_HORIZON: usize = 10_000;

impl MpcSettings {
    /// The vertical-speed constraint in its typed form.
    pub fn vz_bound(&self) -> VzBound {
        match (self.state_constraints, self.vz_soft) {
            (false, _) => VzBound::None,
            (true, false) => VzBound::Hard {
                vz_max: self.vz_max,
            },
            (true, true) => VzBound::Soft {
                vz_max: self.vz_max,
                rho: self.soft_penalty,
            },
        }
    }
    /// The report's control-constraints-only configuration (Table 4.1).
    pub fn control_only() -> Self {
        Self {
            state_constraints: false,
            ..Self::default()
        }
    }

    /// The report's QP: neither tilt bounds nor the envelope measures (heading frame,
    /// governor, tilt compensation); `state_constraints` as given (Table 4.1: false,
    /// Table 4.2: true).
    pub fn report(state_constraints: bool) -> Self {
        Self {
            state_constraints,
            tilt_constraints: false,
            rate_constraints: false,
            heading_frame: false,
            max_position_error: f64::INFINITY,
            tilt_compensation: false,
            exact_attitude: false,
            max_vertical_speed: f64::INFINITY,
            // as before session 7, so that the report's tables stay reproducible
            max_shift: usize::MAX,
            ..Self::default()
        }
    }

    /// Check every setting; the first violation is returned as
    /// [`CtrlError::InvalidSetting`].
    pub fn validate(&self) -> Result<(), CtrlError> {
        if self.horizon == 0 {
            return Err(bad("horizon", "must be >= 1"));
        }
        if self.horizon > MAX_HORIZON {
            return Err(bad("horizon", "must be <= 10000"));
        }
        validate_lq(&self.q, &self.r, self.dt)?;
        if !(self.vz_max.is_finite() && self.vz_max > 0.0) {
            return Err(bad("vz_max", "must be finite and > 0"));
        }
        if !(self.soft_penalty.is_finite() && self.soft_penalty > 0.0) {
            return Err(bad("soft_penalty", "must be finite and > 0"));
        }
        self.limits.validate()?;
        if !(self.tol.is_finite() && self.tol > 0.0 && self.tol < 1.0) {
            return Err(bad("tol", "must be in (0, 1)"));
        }
        if !(self.tol_ktratio.is_finite() && self.tol_ktratio > 0.0 && self.tol_ktratio < 1.0) {
            return Err(bad("tol_ktratio", "must be in (0, 1)"));
        }
        if self.max_iter == 0 {
            return Err(bad("max_iter", "must be >= 1"));
        }
        if self.max_work > MAX_WORK {
            return Err(bad("max_work", "must be <= 1e12 (0 for none)"));
        }
        validate_max_tilt(self.max_tilt)?;
        validate_max_rate(self.max_rate)?;
        if !(self.max_yaw_rate.is_finite() && self.max_yaw_rate > 0.0) {
            return Err(bad("max_yaw_rate", "must be finite and > 0 (rad/s)"));
        }
        if !(self.max_yaw_error > 0.0 && self.max_yaw_error <= core::f64::consts::PI) {
            return Err(bad("max_yaw_error", "must be in (0, pi] rad"));
        }
        if !(self.envelope_penalty.is_finite() && self.envelope_penalty > 0.0) {
            return Err(bad("envelope_penalty", "must be finite and > 0"));
        }
        if self.max_vertical_speed.is_nan() || self.max_vertical_speed < 2.0 {
            return Err(bad(
                "max_vertical_speed",
                "must be >= 2 m/s (infinity turns the envelope vz bound off)",
            ));
        }
        if self.max_position_error.is_nan() || self.max_position_error <= 0.0 {
            return Err(bad(
                "max_position_error",
                "must be > 0 (m; infinity turns the governor off)",
            ));
        }
        if self.deadline.is_nan() || self.deadline <= 0.0 {
            return Err(bad("deadline", "must be > 0 s (infinity for none)"));
        }
        let f = &self.fast;
        if f.max_active == 0 || f.max_active > 4096 {
            return Err(bad("fast.max_active", "must be in 1..=4096"));
        }
        if !(f.tol_primal.is_finite() && f.tol_primal > 0.0 && f.tol_primal < 1e-3) {
            return Err(bad("fast.tol_primal", "must be in (0, 1e-3)"));
        }
        if !(f.tol_dual.is_finite() && f.tol_dual > 0.0 && f.tol_dual < 1e-3) {
            return Err(bad("fast.tol_dual", "must be in (0, 1e-3)"));
        }
        if !(f.admm_sigma.is_finite() && f.admm_sigma > 0.0) {
            return Err(bad("fast.admm_sigma", "must be finite and > 0"));
        }
        if !(f.ipm_tol.is_finite() && f.ipm_tol > 0.0 && f.ipm_tol < 1e-3) {
            return Err(bad("fast.ipm_tol", "must be in (0, 1e-3)"));
        }
        Ok(())
    }
}
