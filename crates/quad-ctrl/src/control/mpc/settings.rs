//! Settings of the MPC: horizon, weights, constraints and QP-solver options.

use super::fast::FastSettings;
use crate::control::lqr::validate_lq;
pub use crate::control::lqr::{REPORT_Q, REPORT_R};
use crate::error::CtrlError;
use quad_dyn::{RotorLimits, NU, NX};

/// The vertical-speed constraint of the QP, as the QP, its layout and the fast path
/// see it: the one typed form of the settings' `state_constraints`, `vz_soft`, `vz_max`
/// and `soft_penalty` ([`MpcSettings::vz_bound`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VzBound {
    /// No state constraint (the report's Table 4.1 configuration).
    None,
    /// `|vz_k| <= vz_max` (m/s), hard: the QP can be infeasible.
    Hard {
        /// Bound (m/s).
        vz_max: f64,
    },
    /// `|vz_k| <= vz_max + sigma_k`, exact penalty `rho sigma_k`: always feasible.
    Soft {
        /// Bound (m/s).
        vz_max: f64,
        /// Penalty per m/s of violation, per predicted step (cost units).
        rho: f64,
    },
}

impl VzBound {
    /// The bound (m/s) and, for a soft bound, its penalty; `None` without a bound.
    pub fn params(&self) -> Option<(f64, Option<f64>)> {
        match *self {
            Self::None => None,
            Self::Hard { vz_max } => Some((vz_max, None)),
            Self::Soft { vz_max, rho } => Some((vz_max, Some(rho))),
        }
    }

    /// Whether there is a bound at all.
    pub fn is_some(&self) -> bool {
        !matches!(self, Self::None)
    }

    /// Whether the bound is soft.
    pub fn is_soft(&self) -> bool {
        matches!(self, Self::Soft { .. })
    }
}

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
    /// Clarabel's time limit per solve (s); on expiry the fallback applies. Default infinity
    /// (deterministic runs); a deployment sets it below the control period.
    pub time_limit: f64,
    /// Answer from the certified fast path ([`super::fast`]) when it can, with
    /// Clarabel behind it. Default true; false uses Clarabel on every step.
    pub fast_path: bool,
    /// Fast-path settings (active-set size, corrections, KKT tolerances).
    pub fast: FastSettings,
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
            time_limit: f64::INFINITY,
            fast_path: true,
            fast: FastSettings::default(),
            offset_free: false,
        }
    }
}

fn bad(name: &'static str, reason: &'static str) -> CtrlError {
    CtrlError::InvalidSetting { name, reason }
}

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
        if self.time_limit.is_nan() || self.time_limit <= 0.0 {
            return Err(bad("time_limit", "must be > 0 (infinity for none)"));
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
        Ok(())
    }
}
