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
//!    linear penalty `+-rho c` on `x_k`, valid while `c' x_k` stays beyond the bound).
//!    Every row of the QP is held this way: the rotor boxes and each state row
//!    `|c' x_k| <= b` (vz, the tilt octagon's facets, the rate bounds).
//!    A bounded number of corrections is allowed; then the path declines.
//! 3. When it declines, the caller solves with Clarabel and hands its active set back
//!    through [`FastMpc::set_active_set`] for the next step.
//!
//! Everything is preallocated in [`FastMpc::new`]; [`FastMpc::solve`] does not allocate.

mod active_set;
mod admm;
mod budget;
mod factor;
mod ipm;
mod outcome;
mod riccati;
mod rows;
mod settings;

pub use budget::{Exhausted, StepBudget};
pub use outcome::{DeclineReason, FastOutcome};
use rows::SparseRow;
pub use rows::{Constraint, Side};
pub use settings::FastSettings;

pub use super::state_rows::VzBound;
use super::state_rows::{RowKind, StateRows, MAX_STATE_ROWS};
use crate::control::lqr::LqrDesign;
use crate::error::CtrlError;
use admm::Admm;
use ipm::Ipm;
use nalgebra::SMatrix;
use quad_dyn::{Input, MatA, MatB, State, NU, NX};

/// The LQ stage model both iterative tiers (ADMM, interior point) are built on: the
/// prediction model `(a, b)`, the diagonal weights, the terminal weight `P` and the
/// horizon.
#[derive(Debug, Clone, Copy)]
struct StageModel<'m> {
    a: &'m MatA,
    b: &'m MatB,
    q_diag: &'m State,
    r_diag: &'m Input,
    p_term: &'m MatA,
    horizon: usize,
}

/// Active-set corrections allowed from an ADMM guess before ADMM resumes.
const ADMM_CORRECTIONS: usize = 2;

/// Largest Schur-complement table ([`FastMpc`]'s `schur_table`, `C H^-1 C'` over every
/// pair of constraint rows, `((4 + r) N)^2` entries for `r` state rows) precomputed at
/// setup: 6e6 entries (48 MB; with the default rows, vz, four tilt facets and three
/// rates, up to N = 204: 46 MB at N = 200, 2.9 MB at N = 50). Larger problems compute
/// the needed entries on every constrained step instead.
pub const SCHUR_TABLE_MAX_ENTRIES: usize = 6_000_000;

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
    /// Every state row of the QP (vz first when there is one): each can be active.
    rows: StateRows,
    /// The rows' functionals by their nonzeros (same order as `rows`).
    sparse: [SparseRow; MAX_STATE_ROWS],
    /// `c_r' B e_i` per state row `r` and rotor `i`: how rotor `i` of stage `k - 1` moves
    /// row `r` at step `k`.
    row_gain: [[f64; NU]; MAX_STATE_ROWS],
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
    relaxed: Vec<Side>, // per predicted step k and state row r (index k * rows + r): relaxed side
    active: Vec<Constraint>,
    next_active: Vec<Constraint>,
    lambda: Vec<f64>,
    schur: Vec<f64>,
    /// The Cholesky factor of the last active-set solve's Schur complement (lower
    /// triangle, row stride `max_active`), reused over the leading rows that the next
    /// solve shares with it (`factor_rows`).
    schur_work: Vec<f64>,
    /// The rows of `schur_work` that are a valid factor, in order.
    factor_rows: Vec<Constraint>,
    /// Table row and sign of each active row (the Schur gather's index).
    base: Vec<(usize, f64)>,
    keep: Vec<bool>,
    rhs: Vec<f64>,
    overflow: bool,
    /// Per predicted step `k` and state row `r` (index `k * rows + r`): a state bound
    /// dropped as dependent on active rotor bounds.
    dependent: Vec<Side>,
    relaxed_in_scan: bool,
    /// The Schur/sensitivity table `C H^-1 C'` over every pair of base constraint rows
    /// (`((4 + r) N)^2` entries), computed at setup; empty above [`SCHUR_TABLE_MAX_ENTRIES`].
    schur_table: Vec<f64>,
    /// Cold-start active-set predictor (`None` when `admm_max_iter == 0`).
    admm: Option<Admm>,
    /// The interior-point tier (`None` when `ipm_max_iter == 0`).
    ipm: Option<Box<Ipm>>,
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
        if let Some(pos) = rows.as_slice().iter().position(|r| r.kind == RowKind::Vz) {
            if pos != 0 {
                return Err(CtrlError::InvalidSetting {
                    name: "state rows",
                    reason: "the vz row must come first",
                });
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
        let model = StageModel {
            a,
            b,
            q_diag,
            r_diag,
            p_term,
            horizon: n,
        };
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
            Some(
                Admm::new(
                    &model,
                    (du_lo, du_hi, rows),
                    sig_u,
                    settings.admm_sigma,
                    settings.admm_max_iter,
                )
                .ok_or(CtrlError::Numerical {
                    what: "fast path",
                    reason: "augmented Riccati recursion of the ADMM predictor failed",
                })?,
            )
        };
        if !(settings.ipm_tol.is_finite() && settings.ipm_tol > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "ipm_tol",
                reason: "must be finite and > 0",
            });
        }
        let ipm = (settings.ipm_max_iter > 0).then(|| {
            Box::new(Ipm::new(
                &model,
                (du_lo, du_hi),
                rows,
                settings.ipm_max_iter,
                settings.ipm_tol,
            ))
        });
        let m = settings.max_active;
        let nr = rows.len();
        let mut row_gain = [[0.0; NU]; MAX_STATE_ROWS];
        for (g, r) in row_gain.iter_mut().zip(rows.as_slice()) {
            for (i, gi) in g.iter_mut().enumerate() {
                *gi = r.c.dot(&b.column(i));
            }
        }
        let mut sparse = [SparseRow::new(&State::zeros()); MAX_STATE_ROWS];
        for (sr, r) in sparse.iter_mut().zip(rows.as_slice()) {
            *sr = SparseRow::new(&r.c);
        }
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
            rows: *rows,
            sparse,
            row_gain,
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
            relaxed: vec![Side::None; (n + 1) * nr],
            active: Vec::with_capacity(m),
            next_active: Vec::with_capacity(m),
            lambda: vec![0.0; m],
            schur: vec![0.0; m * m],
            schur_work: vec![0.0; m * m],
            factor_rows: Vec::with_capacity(m),
            base: vec![(0, 0.0); m],
            keep: vec![true; m],
            rhs: vec![0.0; m],
            overflow: false,
            dependent: vec![Side::None; (n + 1) * nr],
            relaxed_in_scan: false,
            schur_table: Vec::new(),
            admm,
            ipm,
            last_lambda_min: 0.0,
        };
        if fp.n_base().saturating_mul(fp.n_base()) <= SCHUR_TABLE_MAX_ENTRIES {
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

    /// Relaxed soft bounds per predicted step `k` and state row `r`, at index
    /// `k * rows + r` (`rows`: the number of state rows, [`FastMpc::state_rows`]).
    pub fn relaxed(&self) -> &[Side] {
        &self.relaxed
    }

    /// Whether the last plan holds a state row other than vz (a tilt facet or a rate
    /// bound) in its active set, or has one relaxed.
    pub fn holds_envelope_row(&self) -> bool {
        let rows = self.rows.as_slice();
        self.active
            .iter()
            .any(|c| matches!(c, Constraint::Row { row, .. } if rows[*row].kind != RowKind::Vz))
            || self
                .relaxed
                .iter()
                .enumerate()
                .any(|(i, side)| side.is_some() && rows[i % rows.len()].kind != RowKind::Vz)
    }

    /// The state rows the path holds (the QP's, vz first when there is one).
    pub fn state_rows(&self) -> &StateRows {
        &self.rows
    }

    /// Smallest multiplier of the last certified active-set solve (0 when none).
    pub fn last_lambda_min(&self) -> f64 {
        self.last_lambda_min
    }

    /// Number of state rows.
    #[inline]
    fn nr(&self) -> usize {
        self.rows.len()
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
        if let Some(admm) = self.admm.as_mut() {
            admm.shift_carried();
        }
        // 1. the unconstrained plan (no relaxation), checked against every constraint
        for k in 0..=self.horizon {
            self.q_lin[k] = self.q_base[k];
        }
        self.s_lin.iter_mut().for_each(|s| *s = Input::zeros());
        self.pass(x0, false, self.horizon);
        if let Some(ipm) = self.ipm.as_mut() {
            ipm.set_start(&self.us);
        }
        let out = self.active_set_tiers(x0, budget);
        if !matches!(
            out,
            FastOutcome::Declined(DeclineReason::Deadline | DeclineReason::WorkBudget)
        ) {
            if let Some(admm) = self.admm.as_mut() {
                admm.drop_carried();
            }
        }
        match out {
            FastOutcome::Declined(
                DeclineReason::Deadline | DeclineReason::WorkBudget | DeclineReason::NonFinite,
            ) => out,
            FastOutcome::Declined(_) if self.ipm.is_some() => self.interior_point(x0, budget),
            _ => out,
        }
    }

    /// The unconstrained certificate, then the active-set tiers (warm or cold guess, the
    /// ADMM predictor) on the plan of the unconstrained pass just made.
    fn active_set_tiers(&mut self, x0: &State, budget: &mut StepBudget) -> FastOutcome {
        if self.max_violation() <= self.settings.tol_primal {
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
                if is_final(&out) {
                    return out;
                }
            }
        } else {
            let out = self.pdas(x0, 0, self.settings.max_corrections, budget);
            if is_final(&out) {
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
                Err(e) => {
                    if its > 0 {
                        self.admm.as_mut().expect("checked above").carry();
                    }
                    return FastOutcome::Declined(e.into());
                }
            };
            let admm = self.admm.as_mut().expect("checked above");
            let (done, expired) = admm.run(x0, &self.q_base, &self.drift, its > 0, grant, budget);
            its += done;
            budget.spend(done);
            if expired {
                // the next step continues from this iterate (issue 12: work carried)
                admm.carry();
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
            if matches!(
                out,
                FastOutcome::Declined(DeclineReason::Deadline | DeclineReason::WorkBudget)
            ) {
                self.admm.as_mut().expect("checked above").carry();
            }
            if is_final(&out) {
                return out;
            }
        }
        out
    }
}

/// Whether an outcome ends the fast path's tiers: an answer; or out of time or work.
fn is_final(out: &FastOutcome) -> bool {
    matches!(
        out,
        FastOutcome::Unconstrained
            | FastOutcome::ActiveSet { .. }
            | FastOutcome::Declined(DeclineReason::Deadline | DeclineReason::WorkBudget)
    )
}
