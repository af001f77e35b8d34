//! The MPC's certified fast path: cached Riccati solve, active-set prediction and a KKT
//! certificate, ahead of the interior-point solver (Clarabel).
//!
//! # The problem (the same QP as [`super::Mpc`]'s)
//! In deviation inputs `du = u - u_hover` and the hover model `(A, B)` at the control period:
//! ```text
//! min  sum_{k=0}^{N-1} 1/2 du_k' R du_k + sum_{k=1}^{N-1} 1/2 |x_k - r_k|^2_Q
//!      + 1/2 |x_N - r_N|^2_P + rho sum_{k=1}^{N} max(0, |vz_k| - vz_max)
//! s.t. x_{k+1} = A x_k + B du_k,   du_lo <= du_k <= du_hi
//! ```
//! with `P` the DARE solution (the vz term is the exact-penalty form of the soft bound
//! `|vz_k| <= vz_max + sigma_k`, `sigma_k >= 0`; with a hard bound it is a constraint).
//!
//! # Why a Riccati factorization is cached, not recomputed
//! The terminal weight is the DARE solution, so the backward Riccati recursion is
//! stationary: `P_k = P`, `K_k = K` (the LQR gain) at every stage. Each solve is then only
//! the affine part, O(N nx (nx + nu)):
//! ```text
//! backward: p_N = q_N;  h_k = B' p_{k+1} + s_k;  d_k = -G^{-1} h_k;  p_k = q_k + A' p_{k+1} - K' h_k
//! forward:  du_k = -K x_k + d_k;  x_{k+1} = A x_k + B du_k         (G = R + B' P B)
//! ```
//! for linear cost terms `q_k` (states) and `s_k` (inputs).
//!
//! # Certificate
//! 1. Unconstrained plan feasible for every constraint: it is the optimum (convex QP, KKT
//!    with zero multipliers; the penalty is zero there, so it also optimizes the soft QP).
//! 2. Otherwise guess an active set (the previous one shifted by one stage, else the
//!    constraints the unconstrained plan violates), solve the equality-constrained QP by a
//!    Schur complement on the active rows over the cached operator (each column of
//!    `C H^{-1} C'` is one sensitivity pass), and check KKT: primal feasibility of every
//!    inactive constraint, multipliers `>= 0` (and `<= rho` for a soft bound; a soft bound
//!    whose multiplier would exceed `rho` is *relaxed*: it leaves the active set and adds the
//!    linear penalty `+-rho` on `vz_k`, valid while `vz_k` stays beyond the bound).
//!    A bounded number of corrections is allowed; then the path declines.
//! 3. When it declines, the caller solves with Clarabel and hands its active set back
//!    through [`FastMpc::set_active_set`] for the next step.
//!
//! Everything is preallocated in [`FastMpc::new`]; [`FastMpc::solve`] does not allocate.

mod admm;
mod budget;

pub use budget::{Exhausted, StepBudget};

pub use super::settings::VzBound;
use super::settings::{RowKind, StateRow, StateRows};
use crate::control::lqr::LqrDesign;
use crate::error::CtrlError;
use admm::Admm;
use nalgebra::SMatrix;
use quad_dyn::{Input, MatA, MatB, State, NU, NX};

/// Which side of a two-sided bound `|v| <= b` a row is at, if any: a relaxed soft bound
/// (its penalty active), a vz bound found dependent on active rotor bounds, or the
/// ADMM predictor's classification of a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Side {
    /// Neither (inside the bound, not relaxed, not dependent).
    #[default]
    None,
    /// At or beyond the upper bound `+b`.
    Upper,
    /// At or beyond the lower bound `-b`.
    Lower,
}

impl Side {
    /// `Upper` for `true`, `Lower` for `false`.
    #[inline]
    pub fn of(upper: bool) -> Self {
        if upper {
            Self::Upper
        } else {
            Self::Lower
        }
    }

    /// `+1`, `-1`, or `0` for `None`: the sign of the bound.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Upper => 1.0,
            Self::Lower => -1.0,
        }
    }

    /// Whether a side is set.
    #[inline]
    pub fn is_some(self) -> bool {
        self != Self::None
    }
}

/// Index of `vz` in the state.
const VZ: usize = 5;

/// Active-set corrections allowed from an ADMM guess before ADMM resumes.
const ADMM_CORRECTIONS: usize = 2;

/// Largest horizon for which the Schur-complement table ([`FastMpc`]'s `schur_table`,
/// `C H^-1 C'` over every pair of constraint rows) is precomputed at setup
/// (`(5 N)^2` entries: 8 MB at N = 200, 20 MB at the limit). Longer horizons compute
/// the needed entries on every constrained step instead.
pub const SCHUR_TABLE_MAX_HORIZON: usize = 320;

/// One inequality of the QP held as an equality in the active set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Constraint {
    /// Rotor bound on input `i` at stage `k` (`0..N`), at its upper (`true`) or lower bound.
    Rotor {
        /// Stage.
        k: usize,
        /// Rotor index `0..4`.
        i: usize,
        /// Upper (`true`) or lower bound.
        upper: bool,
    },
    /// Vertical-speed bound at predicted step `k` (`1..=N`), `+vz_max` (`true`) or `-vz_max`.
    Vz {
        /// Predicted step.
        k: usize,
        /// Upper (`true`) or lower bound.
        upper: bool,
    },
}

/// Settings of the fast path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastSettings {
    /// Largest active set handled (rows of the Schur complement). Default 256.
    pub max_active: usize,
    /// Active-set corrections allowed after the first guess. Default 8.
    pub max_corrections: usize,
    /// Largest first guess tried without a warm start (the constraints violated by the
    /// unconstrained plan); larger cold problems go to the QP solver. Default 32.
    pub max_cold_active: usize,
    /// Primal feasibility tolerance on inactive constraints (N for rotors, m/s for vz).
    /// Default 1e-9.
    pub tol_primal: f64,
    /// Iteration limit of the ADMM active-set predictor (`fastpath/admm.rs`) used when there is no
    /// usable warm start (a large cold guess, or the warm-started iteration declined);
    /// 0 turns it off. Default 200 (the first step of S1 needs 60; at N = 200 an iteration
    /// costs about 45 us on the 2-core machine, estimated from the cold starts in
    /// `docs/fastpath.md`, so the limit is about 9 ms).
    pub admm_max_iter: usize,
    /// ADMM penalty, relative to the curvature of the cost-to-go in each row
    /// (`R + B' P B` for the rotors, `P_vz,vz` for vz). Default 10 (measured on the
    /// first step of S1 at N = 200, docs/fastpath.md).
    pub admm_sigma: f64,
    /// Dual feasibility tolerance on multipliers, relative to `max(1, |lambda|_inf)`.
    /// Default 1e-9.
    pub tol_dual: f64,
}

impl Default for FastSettings {
    fn default() -> Self {
        Self {
            max_active: 256,
            max_corrections: 8,
            max_cold_active: 32,
            tol_primal: 1e-9,
            admm_max_iter: 200,
            admm_sigma: 10.0,
            tol_dual: 1e-9,
        }
    }
}

/// Which path answered, or why the fast path declined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FastOutcome {
    /// The unconstrained plan is feasible: certified optimal with zero multipliers.
    Unconstrained,
    /// An active set passed the KKT check after `corrections` corrections.
    ActiveSet {
        /// Corrections made after the first guess.
        corrections: usize,
        /// Size of the final active set.
        active: usize,
        /// ADMM iterations that predicted the first guess (0: the guess came from the
        /// previous step or from the unconstrained plan).
        admm_iterations: usize,
    },
    /// The fast path gave up; the caller must solve with the QP solver.
    Declined(DeclineReason),
}

/// Why the fast path declined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeclineReason {
    /// More active constraints than [`FastSettings::max_active`].
    TooManyActive,
    /// KKT not satisfied within [`FastSettings::max_corrections`] corrections.
    NoCertificate,
    /// The Schur complement was not positive definite (dependent active rows).
    Degenerate,
    /// Non-finite data.
    NonFinite,
    /// A state bound this path does not hold as an active constraint (a tilt row) is
    /// violated by its plan.
    UnsupportedRow,
    /// The step's deadline passed ([`StepBudget`]).
    Deadline,
    /// The step's work budget ran out ([`StepBudget`]).
    WorkBudget,
}

impl From<Exhausted> for DeclineReason {
    fn from(e: Exhausted) -> Self {
        match e {
            Exhausted::Deadline => Self::Deadline,
            Exhausted::Work => Self::WorkBudget,
        }
    }
}

/// Cached Riccati factorization and workspaces for the MPC fast path.
#[derive(Debug, Clone)]
pub struct FastMpc {
    horizon: usize,
    a: MatA,
    b: MatB,
    at: MatA,
    bt: SMatrix<f64, NU, NX>,
    k: SMatrix<f64, NU, NX>,
    kt: SMatrix<f64, NX, NU>,
    ginv: SMatrix<f64, NU, NU>,
    q_diag: State,
    p_term: MatA,
    du_lo: f64,
    du_hi: f64,
    vz: VzBound,
    /// The state bounds other than vz (tilt): checked on every plan, never active here.
    other_rows: StateRows,
    settings: FastSettings,
    /// Constant drift `c` of the prediction, `x_{k+1} = A x_k + B du_k + c` (the
    /// offset-free MPC's estimated force, mapped through the dynamics); zero by default.
    drift: State,
    // per-solve data
    refs: Vec<State>,   // r_1..r_N at index 0..N-1
    q_base: Vec<State>, // linear state terms, index k = 0..=N (0 unused)
    q_lin: Vec<State>,  // q_base plus relaxed penalties plus multiplier terms
    s_lin: Vec<Input>,  // linear input terms, k = 0..N-1
    p_vec: Vec<State>,  // affine value-function terms p_k
    d_ff: Vec<Input>,   // feed-forward d_k
    xs: Vec<State>,     // x_0..x_N
    us: Vec<Input>,     // du_0..du_{N-1}
    sens_x: Vec<State>, // sensitivity pass states
    sens_u: Vec<Input>, // sensitivity pass inputs
    relaxed: Vec<Side>, // per predicted step k (index k): which soft vz bound is relaxed
    active: Vec<Constraint>,
    next_active: Vec<Constraint>,
    lambda: Vec<f64>,
    schur: Vec<f64>,
    schur_work: Vec<f64>,
    keep: Vec<bool>,
    rhs: Vec<f64>,
    overflow: bool,
    /// Per predicted step `k`: a vz bound dropped as dependent on active rotor bounds.
    dependent: Vec<Side>,
    relaxed_in_scan: bool,
    /// The Schur/sensitivity table `C H^-1 C'` over every pair of base constraint rows
    /// (`(5N)^2` entries), computed at setup; empty above [`SCHUR_TABLE_MAX_HORIZON`].
    schur_table: Vec<f64>,
    /// Cold-start active-set predictor (`None` when `admm_max_iter == 0`).
    admm: Option<Admm>,
    // last result
    last_lambda_min: f64,
}

impl FastMpc {
    /// Build the fast path for the QP above on the LQ `design` (prediction model
    /// `(Ad, Bd)`, terminal weight `P` = its DARE solution, gain `K`). `q_diag`, `r_diag`:
    /// the design's diagonal weights; `du_lo < 0 < du_hi`: rotor bounds relative to
    /// hover (N).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        design: &LqrDesign,
        q_diag: &State,
        r_diag: &Input,
        horizon: usize,
        du_lo: f64,
        du_hi: f64,
        rows: &StateRows,
        settings: FastSettings,
    ) -> Result<Self, CtrlError> {
        let vz = rows.vz_bound();
        let mut other_rows = StateRows::default();
        for r in rows.as_slice() {
            if r.kind != RowKind::Vz {
                other_rows.push(*r);
            }
        }
        if horizon == 0 {
            return Err(CtrlError::InvalidSetting {
                name: "horizon",
                reason: "must be >= 1",
            });
        }
        if !(du_lo < du_hi && du_lo.is_finite() && du_hi.is_finite()) {
            return Err(CtrlError::InvalidSetting {
                name: "du bounds",
                reason: "need finite du_lo < du_hi",
            });
        }
        if settings.max_active == 0 || settings.max_active > 4096 {
            return Err(CtrlError::InvalidSetting {
                name: "max_active",
                reason: "must be in 1..=4096",
            });
        }
        let (a, b, p_term, k) = (&design.ad, &design.bd, &design.p, design.k);
        let g = SMatrix::<f64, NU, NU>::from_diagonal(r_diag) + b.transpose() * p_term * b;
        let gchol = g.cholesky().ok_or(CtrlError::Numerical {
            what: "fast path",
            reason: "R + B' P B is not positive definite",
        })?;
        let ginv = gchol.inverse();
        let n = horizon;
        if !(settings.admm_sigma.is_finite() && settings.admm_sigma > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "admm_sigma",
                reason: "must be finite and > 0",
            });
        }
        let admm = if settings.admm_max_iter == 0 {
            None
        } else {
            let sig_u = settings.admm_sigma * g.diagonal().mean();
            let sig_v = settings.admm_sigma * p_term[(VZ, VZ)];
            Some(
                Admm::new(
                    a,
                    b,
                    q_diag,
                    r_diag,
                    p_term,
                    n,
                    (du_lo, du_hi, vz),
                    sig_u,
                    sig_v,
                    settings.admm_max_iter,
                )
                .ok_or(CtrlError::Numerical {
                    what: "fast path",
                    reason: "augmented Riccati recursion of the ADMM predictor failed",
                })?,
            )
        };
        let m = settings.max_active;
        let mut fp = Self {
            horizon: n,
            a: *a,
            b: *b,
            at: a.transpose(),
            bt: b.transpose(),
            k,
            kt: k.transpose(),
            ginv,
            q_diag: *q_diag,
            p_term: *p_term,
            du_lo,
            du_hi,
            vz,
            other_rows,
            settings,
            drift: State::zeros(),
            refs: vec![State::zeros(); n],
            q_base: vec![State::zeros(); n + 1],
            q_lin: vec![State::zeros(); n + 1],
            s_lin: vec![Input::zeros(); n],
            p_vec: vec![State::zeros(); n + 1],
            d_ff: vec![Input::zeros(); n],
            xs: vec![State::zeros(); n + 1],
            us: vec![Input::zeros(); n],
            sens_x: vec![State::zeros(); n + 1],
            sens_u: vec![Input::zeros(); n],
            relaxed: vec![Side::None; n + 1],
            active: Vec::with_capacity(m),
            next_active: Vec::with_capacity(m),
            lambda: vec![0.0; m],
            schur: vec![0.0; m * m],
            schur_work: vec![0.0; m * m],
            keep: vec![true; m],
            rhs: vec![0.0; m],
            overflow: false,
            dependent: vec![Side::None; n + 1],
            relaxed_in_scan: false,
            schur_table: Vec::new(),
            admm,
            last_lambda_min: 0.0,
        };
        if n <= SCHUR_TABLE_MAX_HORIZON {
            fp.build_schur_table();
        }
        Ok(fp)
    }

    /// Horizon `N`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The LQR gain `K` of the cached factorization.
    pub fn gain(&self) -> &SMatrix<f64, NU, NX> {
        &self.k
    }

    /// Reference states `r_1..r_N` (index `k - 1`) to fill before [`FastMpc::solve`].
    pub fn refs_mut(&mut self) -> &mut [State] {
        &mut self.refs
    }

    /// Set the constant drift `c` of the prediction model, `x_{k+1} = A x_k + B du_k + c`,
    /// for the following solves (zero: no disturbance model, as in the report). Non-finite entries
    /// make [`FastMpc::solve`] decline.
    pub fn set_drift(&mut self, c: &State) {
        self.drift = *c;
    }

    /// The drift set by [`FastMpc::set_drift`].
    pub fn drift(&self) -> &State {
        &self.drift
    }

    /// Planned deviation inputs `du_0..du_{N-1}` (N) of the last solve.
    pub fn inputs(&self) -> &[Input] {
        &self.us
    }

    /// Planned states `x_0..x_N` of the last solve.
    pub fn states(&self) -> &[State] {
        &self.xs
    }

    /// The active set of the last certified solve (or the one set for the next step).
    pub fn active_set(&self) -> &[Constraint] {
        &self.active
    }

    /// Multipliers of [`FastMpc::active_set`] after a certified active-set solve.
    pub fn multipliers(&self) -> &[f64] {
        &self.lambda[..self.active.len()]
    }

    /// Relaxed soft bounds per predicted step (index `k`).
    pub fn relaxed(&self) -> &[Side] {
        &self.relaxed
    }

    /// Smallest multiplier of the last certified active-set solve (0 when none).
    pub fn last_lambda_min(&self) -> f64 {
        self.last_lambda_min
    }

    /// Replace the warm-start guess (for example with the QP solver's active set after the
    /// fast path declined). Soft vz bounds with positive slack go in `relaxed_steps`.
    /// Entries beyond capacity or out of range are ignored.
    pub fn set_active_set(
        &mut self,
        active: impl IntoIterator<Item = Constraint>,
        relaxed_steps: impl IntoIterator<Item = (usize, bool)>,
    ) {
        self.active.clear();
        for c in active {
            if self.active.len() < self.settings.max_active && self.valid(&c) {
                self.active.push(c);
            }
        }
        self.relaxed.iter_mut().for_each(|r| *r = Side::None);
        for (k, upper) in relaxed_steps {
            if (1..=self.horizon).contains(&k) {
                self.relaxed[k] = Side::of(upper);
            }
        }
    }

    fn valid(&self, c: &Constraint) -> bool {
        match *c {
            Constraint::Rotor { k, i, .. } => k < self.horizon && i < NU,
            Constraint::Vz { k, .. } => {
                (1..=self.horizon).contains(&k) && !matches!(self.vz, VzBound::None)
            }
        }
    }

    /// Shift the stored active set and relaxed flags one stage earlier (called at the start
    /// of each solve: the previous step's plan, shifted, is the guess).
    fn shift_guess(&mut self) {
        self.next_active.clear();
        for c in self.active.iter() {
            match *c {
                Constraint::Rotor { k, i, upper } if k >= 1 => self
                    .next_active
                    .push(Constraint::Rotor { k: k - 1, i, upper }),
                Constraint::Vz { k, upper } if k >= 2 => {
                    self.next_active.push(Constraint::Vz { k: k - 1, upper })
                }
                _ => {}
            }
        }
        core::mem::swap(&mut self.active, &mut self.next_active);
        for k in 1..self.horizon {
            self.relaxed[k] = self.relaxed[k + 1];
        }
        self.relaxed[self.horizon] = Side::None;
        self.relaxed[0] = Side::None;
    }

    /// Affine Riccati pass with the linear terms in `q_lin`, `s_lin` from `x0` into
    /// `xs`, `us` (or into the sensitivity buffers when `sens`).
    fn pass(&mut self, x0: &State, sens: bool, first_nonzero: usize) {
        let n = self.horizon;
        let top = if sens && first_nonzero < n {
            // all terms sit at stage `first_nonzero`: p_k = 0 and d_k = 0 above it
            for k in (first_nonzero + 1)..=n {
                self.p_vec[k] = State::zeros();
            }
            for k in (first_nonzero + 1)..n {
                self.d_ff[k] = Input::zeros();
            }
            first_nonzero
        } else {
            self.p_vec[n] = self.q_lin[n];
            n - 1
        };
        // A drift c enters as p_{k+1} + P c (the value function's gradient at A x + B u
        // + c); sensitivity passes are homogeneous (no drift).
        let c = if sens { State::zeros() } else { self.drift };
        let pc = self.p_term * c;
        // backward (affine part of the Riccati recursion; P and K are stationary)
        for k in (0..=top).rev() {
            let pt = self.p_vec[k + 1] + pc;
            let h = self.bt * pt + self.s_lin[k];
            self.d_ff[k] = -(self.ginv * h);
            self.p_vec[k] = self.q_lin[k] + self.at * pt - self.kt * h;
        }
        // forward rollout
        let (xs, us) = if sens {
            (&mut self.sens_x, &mut self.sens_u)
        } else {
            (&mut self.xs, &mut self.us)
        };
        xs[0] = *x0;
        for k in 0..n {
            let u = self.d_ff[k] - self.k * xs[k];
            us[k] = u;
            xs[k + 1] = self.a * xs[k] + self.b * u + c;
        }
    }

    /// Linear state terms from the references: `q_k = -Q r_k` (k < N), `q_N = -P r_N`.
    fn build_base_terms(&mut self) {
        let n = self.horizon;
        self.q_base[0] = State::zeros();
        for k in 1..n {
            self.q_base[k] = -self.q_diag.component_mul(&self.refs[k - 1]);
        }
        self.q_base[n] = -(self.p_term * self.refs[n - 1]);
    }

    fn vz_params(&self) -> Option<(f64, Option<f64>)> {
        self.vz.params()
    }

    /// `q_lin = q_base + relaxed penalties`, `s_lin = 0`.
    fn reset_terms(&mut self) {
        let rho = match self.vz {
            VzBound::Soft { rho, .. } => rho,
            _ => 0.0,
        };
        for k in 0..=self.horizon {
            self.q_lin[k] = self.q_base[k];
            if self.relaxed[k].is_some() {
                self.q_lin[k][VZ] += rho * self.relaxed[k].sign();
            }
        }
        self.s_lin.iter_mut().for_each(|s| *s = Input::zeros());
    }

    /// Value of the constrained quantity of `c` in a trajectory, in "<=" orientation:
    /// returns `(value, bound)` such that the constraint reads `value <= bound`.
    #[inline]
    fn row_value(&self, c: &Constraint, sens: bool) -> (f64, f64) {
        let (xs, us) = if sens {
            (&self.sens_x, &self.sens_u)
        } else {
            (&self.xs, &self.us)
        };
        match *c {
            Constraint::Rotor { k, i, upper } => {
                if upper {
                    (us[k][i], self.du_hi)
                } else {
                    (-us[k][i], -self.du_lo)
                }
            }
            Constraint::Vz { k, upper } => {
                let vz_max = self.vz_params().map(|v| v.0).unwrap_or(f64::INFINITY);
                if upper {
                    (xs[k][VZ], vz_max)
                } else {
                    (-xs[k][VZ], vz_max)
                }
            }
        }
    }

    /// Put a unit linear cost in "<=" orientation on the variable of `c`, scaled by `w`,
    /// into `q_lin` / `s_lin`; returns the stage where it sits.
    #[inline]
    fn add_row_term(&mut self, c: &Constraint, w: f64) -> usize {
        match *c {
            Constraint::Rotor { k, i, upper } => {
                self.s_lin[k][i] += if upper { w } else { -w };
                k
            }
            Constraint::Vz { k, upper } => {
                self.q_lin[k][VZ] += if upper { w } else { -w };
                k
            }
        }
    }

    /// Number of distinct constraint rows up to orientation: `4 N` rotor rows and `N` vz rows.
    #[inline]
    fn n_base(&self) -> usize {
        5 * self.horizon
    }

    /// Index of the row of `c` among the base rows (upper orientation) and its sign.
    #[inline]
    fn base_row(&self, c: &Constraint) -> (usize, f64) {
        match *c {
            Constraint::Rotor { k, i, upper } => (NU * k + i, if upper { 1.0 } else { -1.0 }),
            Constraint::Vz { k, upper } => {
                (NU * self.horizon + k - 1, if upper { 1.0 } else { -1.0 })
            }
        }
    }

    /// Sensitivity pass: the plan for a unit linear cost on the variable of `c` (in its
    /// "<=" orientation), from `x0 = 0` without references, into the sensitivity buffers.
    fn sensitivity(&mut self, c: &Constraint) {
        for k in 0..=self.horizon {
            self.q_lin[k] = State::zeros();
        }
        self.s_lin.iter_mut().for_each(|s| *s = Input::zeros());
        let stage = self.add_row_term(c, 1.0);
        self.pass(&State::zeros(), true, stage);
    }

    /// Precompute `C H^-1 C'` for every pair of base rows. Because the terminal weight is
    /// the DARE solution, the horizon-N problem equals the infinite-horizon one, and these
    /// entries depend on neither the state, the references nor the time: one table serves
    /// every step. Cost at setup: `5 N` sensitivity passes.
    fn build_schur_table(&mut self) {
        let n = self.horizon;
        let nb = self.n_base();
        self.schur_table = vec![0.0; nb * nb];
        for bj in 0..nb {
            let cj = if bj < NU * n {
                Constraint::Rotor {
                    k: bj / NU,
                    i: bj % NU,
                    upper: true,
                }
            } else {
                Constraint::Vz {
                    k: bj - NU * n + 1,
                    upper: true,
                }
            };
            self.sensitivity(&cj);
            for k in 0..n {
                for i in 0..NU {
                    self.schur_table[(NU * k + i) * nb + bj] = -self.sens_u[k][i];
                }
            }
            for k in 1..=n {
                self.schur_table[(NU * n + k - 1) * nb + bj] = -self.sens_x[k][VZ];
            }
        }
        // exact symmetry (the passes agree to rounding)
        for i in 0..nb {
            for j in 0..i {
                let v = 0.5 * (self.schur_table[i * nb + j] + self.schur_table[j * nb + i]);
                self.schur_table[i * nb + j] = v;
                self.schur_table[j * nb + i] = v;
            }
        }
    }

    /// Solve the equality-constrained QP on the current active set. On success `xs`, `us`
    /// hold the solution and `lambda` the multipliers.
    fn solve_eqp(&mut self, x0: &State, budget: &StepBudget) -> Result<(), DeclineReason> {
        // rotor rows first: they are mutually independent, so a dependent row found by the
        // factorization below is always a vz row
        let mut w = 0;
        for r in 0..self.active.len() {
            if matches!(self.active[r], Constraint::Rotor { .. }) {
                self.active.swap(w, r);
                w += 1;
            }
        }
        let m = self.active.len();
        // base solution with relaxed penalties (x0, references)
        self.reset_terms();
        self.pass(x0, false, self.horizon);
        if m == 0 {
            return Ok(());
        }
        // Schur complement S = C H^-1 C' and rhs = C z0 - d
        for j in 0..m {
            let (v, d) = self.row_value(&self.active[j], false);
            self.rhs[j] = v - d;
        }
        if self.schur_table.is_empty() {
            for j in 0..m {
                if budget.expired() {
                    return Err(DeclineReason::Deadline);
                }
                // sensitivity of a unit linear term on row j, from x0 = 0, no references
                let cj = self.active[j];
                self.sensitivity(&cj);
                for i in 0..m {
                    // dz = -H^-1 c_j, so (C H^-1 C')_{ij} = -c_i' dz
                    let (v, _) = self.row_value(&self.active[i], true);
                    self.schur[i * m + j] = -v;
                }
            }
        } else {
            // entries from the table computed at setup (see `build_schur_table`)
            let nb = self.n_base();
            for j in 0..m {
                let (bj, sj) = self.base_row(&self.active[j]);
                for i in 0..m {
                    let (bi, si) = self.base_row(&self.active[i]);
                    self.schur[i * m + j] = si * sj * self.schur_table[bi * nb + bj];
                }
            }
        }
        // Symmetrize, then factor. A row that depends linearly on earlier ones (a vz bound
        // fixed by rotor bounds that are already active) has a zero pivot: drop it from the
        // active set (it holds with the others, or the KKT check adds it back) and refactor.
        for i in 0..m {
            for j in 0..i {
                let s = 0.5 * (self.schur[i * m + j] + self.schur[j * m + i]);
                self.schur[i * m + j] = s;
                self.schur[j * m + i] = s;
            }
        }
        // One factorization that skips dependent rows (zero pivot): a vz bound fixed by
        // active rotor bounds is dropped and remembered; if the plan then violates it,
        // the soft bound is relaxed (its penalty is active) rather than added back (see
        // `collect_violations`).
        self.schur_work[..m * m].copy_from_slice(&self.schur[..m * m]);
        self.lambda[..m].copy_from_slice(&self.rhs[..m]);
        let kept = cholesky_skip_solve(
            &mut self.schur_work[..m * m],
            &mut self.lambda[..m],
            &mut self.keep[..m],
            m,
            budget,
        )
        .ok_or(DeclineReason::Deadline)?;
        if kept == 0 {
            return Err(DeclineReason::Degenerate);
        }
        let mut w = 0;
        for j in 0..m {
            if self.keep[j] {
                self.active[w] = self.active[j];
                self.lambda[w] = self.lambda[j];
                w += 1;
            } else if let Constraint::Vz { k, upper } = self.active[j] {
                self.dependent[k] = Side::of(upper);
            }
        }
        self.active.truncate(w);
        let m = w;
        // final pass with g + C' lambda
        self.reset_terms();
        for j in 0..m {
            let c = self.active[j];
            let l = self.lambda[j];
            self.add_row_term(&c, l);
        }
        self.pass(x0, false, self.horizon);
        if self.xs.iter().any(|x| !x.iter().all(|v| v.is_finite())) {
            return Err(DeclineReason::NonFinite);
        }
        Ok(())
    }

    #[inline]
    fn push_candidate(&mut self, c: Constraint) {
        if self.next_active.len() < self.next_active.capacity() {
            self.next_active.push(c);
        } else {
            self.overflow = true;
        }
    }

    /// Most violated inactive constraints of the current plan, appended to `next_active`
    /// (all violated ones, in stage order). Returns the largest violation.
    fn collect_violations(&mut self) -> f64 {
        self.next_active.clear();
        self.overflow = false;
        self.relaxed_in_scan = false;
        let tol = self.settings.tol_primal;
        let mut worst: f64 = 0.0;
        let n = self.horizon;
        for k in 0..n {
            for i in 0..NU {
                let u = self.us[k][i];
                let up = Constraint::Rotor { k, i, upper: true };
                let lo = Constraint::Rotor { k, i, upper: false };
                if u > self.du_hi + tol && !self.active.contains(&up) {
                    worst = worst.max(u - self.du_hi);
                    self.push_candidate(up);
                } else if u < self.du_lo - tol && !self.active.contains(&lo) {
                    worst = worst.max(self.du_lo - u);
                    self.push_candidate(lo);
                }
            }
        }
        if let Some((vz_max, _)) = self.vz_params() {
            for k in 1..=n {
                let vz = self.xs[k][VZ];
                let up = Constraint::Vz { k, upper: true };
                let lo = Constraint::Vz { k, upper: false };
                if !self.relaxed[k].is_some() {
                    let (violated, c, side) = if vz > vz_max + tol && !self.active.contains(&up) {
                        (vz - vz_max, up, Side::Upper)
                    } else if vz < -vz_max - tol && !self.active.contains(&lo) {
                        (-vz_max - vz, lo, Side::Lower)
                    } else {
                        (0.0, up, Side::None)
                    };
                    if side.is_some() {
                        worst = worst.max(violated);
                        if self.dependent[k] == side {
                            // vz_k is fixed by active rotor bounds and violates its bound. If
                            // rotors of the last stage before it push the same way, they are
                            // the wrong guess: free them and make the vz bound active.
                            // Otherwise no input can meet the bound: with the soft bound its
                            // penalty is active (relax it); a hard bound stays violated and
                            // the path declines.
                            let pushes = side == Side::Upper;
                            let before = self.active.len();
                            self.active.retain(|a| {
                                !matches!(*a, Constraint::Rotor { k: ka, upper, .. }
                                    if ka + 1 == k && upper == pushes)
                            });
                            if self.active.len() < before {
                                self.relaxed_in_scan = true;
                                self.dependent[k] = Side::None;
                                self.push_candidate(c);
                            } else if matches!(self.vz, VzBound::Soft { .. }) {
                                self.relaxed[k] = side;
                                self.relaxed_in_scan = true;
                            } else {
                                self.push_candidate(c);
                            }
                        } else {
                            self.push_candidate(c);
                        }
                    }
                }
            }
        }
        worst
    }

    /// Solve the QP for the current state `x0` and the references in [`FastMpc::refs_mut`].
    pub fn solve(&mut self, x0: &State) -> FastOutcome {
        self.solve_within(x0, &mut StepBudget::unlimited())
    }

    /// [`FastMpc::solve`] within a deadline and a work budget: declines with
    /// [`DeclineReason::Deadline`] or [`DeclineReason::WorkBudget`] when either runs out
    /// before a plan is certified (one unit: one factorization of the active-set solve or
    /// one ADMM iteration; the unconstrained pass is not counted).
    pub fn solve_within(&mut self, x0: &State, budget: &mut StepBudget) -> FastOutcome {
        if !x0.iter().all(|v| v.is_finite())
            || !self.drift.iter().all(|v| v.is_finite())
            || !self.refs.iter().all(|r| r.iter().all(|v| v.is_finite()))
        {
            return FastOutcome::Declined(DeclineReason::NonFinite);
        }
        self.build_base_terms();
        self.shift_guess();
        // 1. the unconstrained plan (no relaxation), checked against every constraint
        for k in 0..=self.horizon {
            self.q_lin[k] = self.q_base[k];
        }
        self.s_lin.iter_mut().for_each(|s| *s = Input::zeros());
        self.pass(x0, false, self.horizon);
        if self.max_violation() <= self.settings.tol_primal {
            if self.other_rows_violated() {
                return FastOutcome::Declined(DeclineReason::UnsupportedRow);
            }
            self.active.clear();
            self.relaxed.iter_mut().for_each(|r| *r = Side::None);
            self.last_lambda_min = 0.0;
            return FastOutcome::Unconstrained;
        }
        // 2. first guess: the shifted previous set, else the violated constraints
        let cold = self.active.is_empty() && self.relaxed.iter().all(|r| !r.is_some());
        if cold {
            let _ = self.collect_violations();
            // A small cold guess is worth a few corrections; a large one (or one that
            // overflows) goes to the ADMM predictor below.
            if !(self.overflow
                || self.next_active.len() > self.settings.max_active
                || self.next_active.len() > self.settings.max_cold_active)
            {
                core::mem::swap(&mut self.active, &mut self.next_active);
                let out = self.pdas(x0, 0, self.settings.max_corrections, budget);
                if !matches!(out, FastOutcome::Declined(_)) || out_of_budget(&out) {
                    return out;
                }
            }
        } else {
            let out = self.pdas(x0, 0, self.settings.max_corrections, budget);
            if !matches!(out, FastOutcome::Declined(_)) || out_of_budget(&out) {
                return out;
            }
        }
        // 3. no usable guess: predict the active set by ADMM, then solve and certify. If
        //    the guess does not certify within a few corrections, ADMM goes on from where
        //    it stopped and the next guess is tried, up to the iteration limit.
        let Some(max_iter) = self.admm.as_ref().map(|a| a.max_iter()) else {
            return FastOutcome::Declined(if cold {
                DeclineReason::TooManyActive
            } else {
                DeclineReason::NoCertificate
            });
        };
        let mut its = 0;
        let mut out = FastOutcome::Declined(DeclineReason::NoCertificate);
        while its < max_iter {
            let grant = match budget.grant(max_iter - its) {
                Ok(g) => g,
                Err(e) => return FastOutcome::Declined(e.into()),
            };
            let admm = self.admm.as_mut().expect("checked above");
            let (done, expired) = admm.run(x0, &self.q_base, &self.drift, its > 0, grant, budget);
            its += done;
            budget.spend(done);
            if expired {
                return FastOutcome::Declined(DeclineReason::Deadline);
            }
            if !admm.moved() {
                // the same guess as the last attempt: it would decline again
                break;
            }
            admm.guess(
                &mut self.active,
                self.settings.max_active,
                &mut self.relaxed,
            );
            let corrections = if its < max_iter {
                self.settings.max_corrections.min(ADMM_CORRECTIONS)
            } else {
                self.settings.max_corrections
            };
            out = self.pdas(x0, its, corrections, budget);
            if !matches!(out, FastOutcome::Declined(_)) || out_of_budget(&out) {
                return out;
            }
        }
        out
    }

    /// Primal-dual active-set iterations (Hintermueller, Ito & Kunisch 2002) from the
    /// guess in `active` / `relaxed`: every correction updates the whole set at once, then
    /// the KKT check is repeated.
    fn pdas(
        &mut self,
        x0: &State,
        admm_iterations: usize,
        max_corrections: usize,
        budget: &mut StepBudget,
    ) -> FastOutcome {
        self.dependent.iter_mut().for_each(|d| *d = Side::None);
        let rho = match self.vz {
            VzBound::Soft { rho, .. } => Some(rho),
            _ => None,
        };
        for corr in 0..=max_corrections {
            if let Err(e) = budget.charge(1) {
                return FastOutcome::Declined(e.into());
            }
            if let Err(reason) = self.solve_eqp(x0, budget) {
                return FastOutcome::Declined(reason);
            }
            let m = self.active.len();
            let lmax = self.lambda[..m].iter().fold(1.0f64, |a, l| a.max(l.abs()));
            let tol_d = self.settings.tol_dual * lmax;
            let mut changed = false;
            // (a) negative multipliers leave; (b) soft bounds above rho are relaxed
            let mut j = 0;
            let mut kept = 0;
            while j < m {
                let c = self.active[j];
                let l = self.lambda[j];
                let over_rho = match (c, rho) {
                    (Constraint::Vz { .. }, Some(rho)) => l - rho > tol_d,
                    _ => false,
                };
                if l < -tol_d {
                    changed = true;
                } else if over_rho {
                    if let Constraint::Vz { k, upper } = c {
                        self.relaxed[k] = Side::of(upper);
                    }
                    changed = true;
                } else {
                    self.active[kept] = c;
                    self.lambda[kept] = l;
                    kept += 1;
                }
                j += 1;
            }
            self.active.truncate(kept);
            // (d) violated inactive constraints (judged on the current plan)
            let violation = self.collect_violations();
            changed |= self.relaxed_in_scan;
            // (c) relaxed bounds that the plan no longer violates go back to the active set
            if let Some((vz_max, _)) = self.vz_params() {
                for k in 1..=self.horizon {
                    let r = self.relaxed[k];
                    if r.is_some() && self.xs[k][VZ] * r.sign() < vz_max - self.settings.tol_primal
                    {
                        self.relaxed[k] = Side::None;
                        self.push_candidate(Constraint::Vz {
                            k,
                            upper: r == Side::Upper,
                        });
                        changed = true;
                    }
                }
            }
            if !changed && violation <= self.settings.tol_primal {
                if self.other_rows_violated() {
                    return FastOutcome::Declined(DeclineReason::UnsupportedRow);
                }
                self.last_lambda_min = self.lambda[..m].iter().copied().fold(0.0, f64::min);
                return FastOutcome::ActiveSet {
                    corrections: corr,
                    active: m,
                    admm_iterations,
                };
            }
            if corr == max_corrections {
                break;
            }
            if self.overflow || kept + self.next_active.len() > self.settings.max_active {
                return FastOutcome::Declined(DeclineReason::TooManyActive);
            }
            for idx in 0..self.next_active.len() {
                let c = self.next_active[idx];
                self.active.push(c);
            }
        }
        FastOutcome::Declined(DeclineReason::NoCertificate)
    }

    /// Whether the current plan violates a state bound other than vz (tilt) by more than
    /// the primal tolerance: such a plan cannot be certified here.
    fn other_rows_violated(&self) -> bool {
        let tol = self.settings.tol_primal;
        self.other_rows.as_slice().iter().any(|r: &StateRow| {
            self.xs[1..]
                .iter()
                .any(|x| r.value(x).abs() > r.bound + tol)
        })
    }

    /// Largest violation of the hard constraints (rotor bounds, and vz bounds unless
    /// relaxed) by the current plan (0 when feasible).
    pub fn max_violation(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for u in self.us.iter() {
            for v in u.iter() {
                worst = worst.max(v - self.du_hi).max(self.du_lo - v);
            }
        }
        if let Some((vz_max, _)) = self.vz_params() {
            for k in 1..=self.horizon {
                if !self.relaxed[k].is_some() {
                    worst = worst.max(self.xs[k][VZ].abs() - vz_max);
                }
            }
        }
        worst
    }
}

/// Dot product with four partial sums (lets the compiler use SIMD lanes; the order of
/// the additions is fixed, so results are reproducible bit for bit).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Cholesky factorization of the symmetric `m x m` row-major `S` that skips rows whose
/// pivot vanishes (rows linearly dependent on the kept rows before them), then solves
/// `S_kept x = b_kept` in place. `keep[j]` tells which rows were kept; `b[j]` of a
/// skipped row is set to 0. Returns the number of kept rows. One `O(m^3 / 3)` pass.
///
/// The factor `L` overwrites the lower triangle row by row; a skipped row and its column
/// are zeroed, so every inner product runs over contiguous rows without a branch.
/// `None` when `budget`'s deadline passes (read every 16 rows).
fn cholesky_skip_solve(
    s: &mut [f64],
    b: &mut [f64],
    keep: &mut [bool],
    m: usize,
    budget: &StepBudget,
) -> Option<usize> {
    let mut kept = 0;
    for j in 0..m {
        if j % 16 == 15 && budget.expired() {
            return None;
        }
        let orig = s[j * m + j];
        let d = {
            let row_j = &s[j * m..j * m + j];
            orig - dot(row_j, row_j)
        };
        if d.is_nan() || d <= 1e-10 * orig.abs() || !d.is_finite() {
            keep[j] = false;
            for k in 0..m {
                s[j * m + k] = 0.0;
            }
            for i in (j + 1)..m {
                s[i * m + j] = 0.0;
            }
            continue;
        }
        keep[j] = true;
        kept += 1;
        let d = d.sqrt();
        s[j * m + j] = d;
        let (head, tail) = s.split_at_mut((j + 1) * m);
        let row_j = &head[j * m..j * m + j];
        for i in (j + 1)..m {
            let row_i = &mut tail[(i - j - 1) * m..(i - j) * m];
            let v = row_i[j] - dot(&row_i[..j], row_j);
            row_i[j] = v / d;
        }
    }
    for i in 0..m {
        if !keep[i] {
            b[i] = 0.0;
            continue;
        }
        let v = b[i] - dot(&s[i * m..i * m + i], &b[..i]);
        b[i] = v / s[i * m + i];
    }
    for i in (0..m).rev() {
        if !keep[i] {
            continue;
        }
        let mut v = b[i];
        for k in (i + 1)..m {
            v -= s[k * m + i] * b[k];
        }
        b[i] = v / s[i * m + i];
    }
    Some(kept)
}

/// Whether a declined outcome ran out of time or work (no further tier may run).
fn out_of_budget(out: &FastOutcome) -> bool {
    matches!(
        out,
        FastOutcome::Declined(DeclineReason::Deadline | DeclineReason::WorkBudget)
    )
}
