//! The interior-point tier: a primal-dual interior point (Mehrotra predictor-corrector)
//! whose Newton systems are solved by a time-varying Riccati recursion, stage by stage,
//! so that one iteration costs `O(N)` whatever the number of active rows.
//!
//! It holds every row of the QP (the rotor boxes and every state row: vz, the tilt
//! octagon, the rate rows, soft or hard), which the active-set tiers cannot hold all of,
//! and runs when they decline (docs/fastpath.md, "Interior-point tier").
//!
//! # The problem, stage by stage (`s = 0..N-1`: `du_s`, `x_{s+1}`, slacks `sigma_{s+1}`)
//! ```text
//! min  sum_s 1/2 du_s' R du_s + 1/2 x_{s+1}' Q_{s+1} x_{s+1} + q_{s+1}' x_{s+1} + rho' sigma_{s+1}
//! s.t. x_{s+1} = A x_s + B du_s + c                      (x_0 given)
//!      du_s <= du_hi,  -du_s <= -du_lo                    (8 rows)
//!      c_j' x - sigma_j <= b_j,  -c_j' x - sigma_j <= b_j,  -sigma_j <= 0   (soft row j)
//!      c_j' x <= b_j,  -c_j' x <= b_j                     (hard row j)
//! ```
//! with `Q_N = P` (the DARE solution). Each inequality `a_i' z <= h_i` gets a slack
//! `t_i >= 0` (`a_i' z + t_i = h_i`) and a multiplier `lambda_i >= 0`.
//!
//! # One Newton step
//! With `W_i = lambda_i / t_i`, eliminating `dt` and `dlambda` row by row leaves an LQ
//! problem in `(du, dx, dsigma)` with `R~ = R + diag(W_up + W_lo)`; each slack `sigma_j`
//! is then eliminated stage-wise (a scalar), which adds the rank-one term
//! `alpha_j c_j c_j'` to `Q` (`alpha_j = W_+ + W_- - (W_- - W_+)^2 / (W_+ + W_- + W_0)`).
//! The LQ problem with homogeneous dynamics (every iterate meets the dynamics exactly)
//! is solved by the Riccati recursion
//! ```text
//! P_N = Q~_N;  G_s = R~_s + B' P_{s+1} B;  K_s = G_s^-1 B' P_{s+1} A;
//! P_s = Q~_s + A' P_{s+1} A - (B' P_{s+1} A)' K_s
//! ```
//! (`A` is applied through its nonzeros), whose factors serve both the predictor and
//! the corrector solve. The dynamics multipliers are the costates of that LQ problem.
//!
//! # The certificate
//! The iteration stops when, on the iterate itself, the dual residual (stationarity of
//! the Lagrangian, computed from the primal point, the multipliers and the costates, not
//! from the Newton system), the primal residual of every row and the complementarity
//! `t_i lambda_i` of every row are below their tolerances. The applied plan is then the
//! inputs projected onto the rotor box (they move by at most the primal tolerance) and
//! the states rolled out from them exactly.
//!
//! # The polish
//! The directions lose their precision before the complementarity reaches its
//! tolerance on most hard states (the weights of rows at their bounds reach 1e14 and
//! more). From the iteration where the complementarity is below [`POLISH_FROM_GAP`] and
//! the dual residual below [`POLISH_FROM_DUAL`], each iteration first tries the polish
//! (`polish.rs`): the exact solution on the rows the iterate holds active, by the method
//! of multipliers with conjugate gradients on one Riccati factorization with moderate
//! weights, corrected like a primal-dual active set and checked by the same certificate.
//! An answer is the polish's or the iterate's, whichever certifies first.

// Stage- and row-indexed numerics: the indices are the math's (s, i, j).
#![allow(clippy::needless_range_loop)]

use super::super::state_rows::MAX_STATE_ROWS;
use super::*;

mod answer;
mod iterate;
mod newton;
mod polish;

use polish::Weights;

/// Iterative refinements of each Newton direction (measured on the recorded hard
/// states at N = 50: none certified 1 of 602 steps, one 10, two 29; docs/fastpath.md).
const REFINEMENTS: usize = 2;

/// State rows per stage at most.
const R: usize = MAX_STATE_ROWS;
/// Inequality rows per stage at most: 8 rotor rows, 3 per state row.
const NI: usize = 2 * NU + 3 * R;
/// Per-stage row data.
type Rows = [f64; NI];
/// Per-stage state-row data.
type PerRow = [f64; R];
type Gain = SMatrix<f64, NU, NX>;
type MatU = SMatrix<f64, NU, NU>;

/// Largest relative complementarity at which a polish is tried (measured on the
/// recorded hard states, docs/fastpath.md).
const POLISH_FROM_GAP: f64 = 1e-4;

/// Largest relative dual residual at which a polish is tried.
const POLISH_FROM_DUAL: f64 = 1e-6;

/// Fraction of the distance to the boundary a step may go.
const TO_BOUNDARY: f64 = 0.995;

/// Why the interior point did not answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum IpmFail {
    /// Its iteration limit ([`FastSettings::ipm_max_iter`]) was reached.
    Iterations,
    /// A Riccati factor was not positive definite, or a value became non-finite.
    Numerical,
    /// The step's budget ran out.
    Budget(Exhausted),
}

/// Where the rows of one state row sit in a stage's [`Rows`].
#[inline]
fn row_at(j: usize) -> usize {
    2 * NU + 3 * j
}

/// The interior-point tier's data and workspaces (all allocated at setup).
#[derive(Debug, Clone)]
pub(super) struct Ipm {
    n: usize,
    b: MatB,
    bt: SMatrix<f64, NU, NX>,
    /// Nonzeros of `A`: (row, column, value).
    a_nz: Vec<(usize, usize, f64)>,
    q_diag: State,
    r_diag: Input,
    p_term: MatA,
    du_lo: f64,
    du_hi: f64,
    nr: usize,
    rows: [SparseRow; R],
    bound: PerRow,
    /// Penalty per unit of violation of a soft row; 0 for a hard row.
    rho: PerRow,
    soft: [bool; R],
    /// The rows of a stage that exist (rotor rows; 2 per hard, 3 per soft state row).
    used: [usize; NI],
    n_used: usize,
    max_iter: usize,
    tol: f64,
    /// The unconstrained plan of the step: the starting inputs.
    u_start: Vec<Input>,
    // iterate
    u: Vec<Input>,
    x: Vec<State>,
    sig: Vec<PerRow>,
    t: Vec<Rows>,
    lam: Vec<Rows>,
    nu: Vec<State>,
    // step
    du: Vec<Input>,
    dx: Vec<State>,
    dsig: Vec<PerRow>,
    dt: Vec<Rows>,
    dlam: Vec<Rows>,
    // the direction before a refinement, and the residual it leaves
    du1: Vec<Input>,
    dx1: Vec<State>,
    dsig1: Vec<PerRow>,
    dt1: Vec<Rows>,
    dl1: Vec<Rows>,
    res_u: Vec<Input>,
    res_sig: Vec<PerRow>,
    // residuals and right-hand sides
    rp: Vec<Rows>,
    rc: Vec<Rows>,
    // factorization
    kk: Vec<Gain>,
    ginv: Vec<MatU>,
    alpha: Vec<PerRow>,
    delta: Vec<PerRow>,
    s_sum: Vec<PerRow>,
    gx: Vec<State>,
    gu: Vec<Input>,
    gsig: Vec<PerRow>,
    d_ff: Vec<Input>,
    iterations: usize,
    /// Which weights the factorization takes (`polish.rs`).
    weights: Weights,
    // the polish: penalties and multipliers per row, relaxed side per state row
    pw: Vec<Rows>,
    py: Vec<Rows>,
    rel: Vec<PerRow>,
    // the polish's conjugate gradients: residual, direction, dual operator on it
    cg_r: Vec<Rows>,
    cg_p: Vec<Rows>,
    cg_mp: Vec<Rows>,
    // the iterate saved while a polish is tried
    su: Vec<Input>,
    sx: Vec<State>,
    ssig: Vec<PerRow>,
    st: Vec<Rows>,
    slam: Vec<Rows>,
    /// Polishes tried and certified in the last solve.
    polishes: (usize, usize),
}

impl Ipm {
    /// The tier for horizon `n`, prediction model `(a, b)`, weights, rotor bounds relative
    /// to hover and the state rows.
    pub(super) fn new(
        model: &StageModel<'_>,
        du: (f64, f64),
        state_rows: &StateRows,
        max_iter: usize,
        tol: f64,
    ) -> Self {
        let StageModel {
            a,
            b,
            q_diag,
            r_diag,
            p_term,
            horizon: n,
        } = *model;
        let mut a_nz = Vec::new();
        for j in 0..NX {
            for i in 0..NX {
                if a[(i, j)] != 0.0 {
                    a_nz.push((i, j, a[(i, j)]));
                }
            }
        }
        let empty = SparseRow::new(&State::zeros());
        let mut rows = [empty; R];
        let mut bound = [0.0; R];
        let mut rho = [0.0; R];
        let mut soft = [false; R];
        let list = state_rows.as_slice();
        for (j, r) in list.iter().enumerate().take(R) {
            rows[j] = SparseRow::new(&r.c);
            bound[j] = r.bound;
            rho[j] = r.rho.unwrap_or(0.0);
            soft[j] = r.rho.is_some();
        }
        let mut used = [0; NI];
        let mut n_used = 0;
        for i in 0..2 * NU {
            used[n_used] = i;
            n_used += 1;
        }
        for j in 0..list.len().min(R) {
            let len = if soft[j] { 3 } else { 2 };
            for i in row_at(j)..row_at(j) + len {
                used[n_used] = i;
                n_used += 1;
            }
        }
        let zr = [0.0; NI];
        let zp = [0.0; R];
        Self {
            n,
            b: *b,
            bt: b.transpose(),
            a_nz,
            q_diag: *q_diag,
            r_diag: *r_diag,
            p_term: *p_term,
            du_lo: du.0,
            du_hi: du.1,
            nr: list.len().min(R),
            rows,
            bound,
            rho,
            soft,
            used,
            n_used,
            max_iter,
            tol,
            u_start: vec![Input::zeros(); n],
            u: vec![Input::zeros(); n],
            x: vec![State::zeros(); n + 1],
            sig: vec![zp; n],
            t: vec![zr; n],
            lam: vec![zr; n],
            nu: vec![State::zeros(); n],
            du: vec![Input::zeros(); n],
            dx: vec![State::zeros(); n + 1],
            dsig: vec![zp; n],
            dt: vec![zr; n],
            dlam: vec![zr; n],
            du1: vec![Input::zeros(); n],
            dx1: vec![State::zeros(); n + 1],
            dsig1: vec![zp; n],
            dt1: vec![zr; n],
            dl1: vec![zr; n],
            res_u: vec![Input::zeros(); n],
            res_sig: vec![zp; n],
            rp: vec![zr; n],
            rc: vec![zr; n],
            kk: vec![Gain::zeros(); n],
            ginv: vec![MatU::zeros(); n],
            alpha: vec![zp; n],
            delta: vec![zp; n],
            s_sum: vec![zp; n],
            gx: vec![State::zeros(); n + 1],
            gu: vec![Input::zeros(); n],
            gsig: vec![zp; n],
            d_ff: vec![Input::zeros(); n],
            iterations: 0,
            weights: Weights::Newton,
            pw: vec![zr; n],
            py: vec![zr; n],
            rel: vec![zp; n],
            cg_r: vec![zr; n],
            cg_p: vec![zr; n],
            cg_mp: vec![zr; n],
            su: vec![Input::zeros(); n],
            sx: vec![State::zeros(); n + 1],
            ssig: vec![zp; n],
            st: vec![zr; n],
            slam: vec![zr; n],
            polishes: (0, 0),
        }
    }

    /// The starting inputs of the next solve (the step's unconstrained plan; they are
    /// moved inside the rotor box).
    pub(super) fn set_start(&mut self, us: &[Input]) {
        self.u_start.copy_from_slice(us);
    }

    /// Polishes tried and certified in the last solve.
    pub(super) fn polishes(&self) -> (usize, usize) {
        self.polishes
    }

    /// Iterations of the last solve.
    pub(super) fn iterations(&self) -> usize {
        self.iterations
    }

    /// The planned inputs of the last converged solve.
    pub(super) fn inputs(&self) -> &[Input] {
        &self.u
    }

    /// Slack of state row `j` at predicted step `k = 1..N` of the last solve.
    pub(super) fn slack(&self, k: usize, j: usize) -> f64 {
        self.sig[k - 1][j]
    }

    /// Whether inequality row `i` of stage `s` is active at the last solve (its
    /// multiplier above its slack).
    pub(super) fn active(&self, s: usize, i: usize) -> bool {
        self.lam[s][i] > self.t[s][i]
    }

    /// Whether state row `j` at predicted step `k` is active on its `+` (`Some(true)`)
    /// or `-` side (`Some(false)`), or neither.
    pub(super) fn state_row_active(&self, k: usize, j: usize) -> Option<bool> {
        let i = row_at(j);
        if self.active(k - 1, i) {
            Some(true)
        } else if self.active(k - 1, i + 1) {
            Some(false)
        } else {
            None
        }
    }

    /// Whether rotor `i` at stage `s` is at its upper (`Some(true)`) or lower bound.
    pub(super) fn rotor_active(&self, s: usize, i: usize) -> Option<bool> {
        if self.active(s, 2 * i) {
            Some(true)
        } else if self.active(s, 2 * i + 1) {
            Some(false)
        } else {
            None
        }
    }

    /// Number of state rows.
    pub(super) fn state_rows(&self) -> usize {
        self.nr
    }

    /// `y = A x` through the nonzeros of `A`.
    #[inline]
    fn a_mul(&self, x: &State) -> State {
        let mut y = State::zeros();
        for &(i, j, v) in &self.a_nz {
            y[i] += v * x[j];
        }
        y
    }

    /// `y = A' x`.
    #[inline]
    fn at_mul(&self, x: &State) -> State {
        let mut y = State::zeros();
        for &(i, j, v) in &self.a_nz {
            y[j] += v * x[i];
        }
        y
    }

    /// `Q_k x` (the cost's own weight: `diag(q)` for `k < N`, `P` at `N`).
    #[inline]
    fn q_mul(&self, k: usize, x: &State) -> State {
        if k < self.n {
            self.q_diag.component_mul(x)
        } else {
            self.p_term * x
        }
    }

    /// Solve the QP from `x0` with the linear state terms `q_lin` (index `k = 0..=N`) and
    /// the drift `c`. On success the plan is in [`Ipm::inputs`] (projected onto the rotor
    /// box) and the rolled-out states are written into `xs`.
    pub(super) fn solve(
        &mut self,
        x0: &State,
        q_lin: &[State],
        drift: &State,
        xs: &mut [State],
        budget: &mut StepBudget,
    ) -> Result<usize, IpmFail> {
        self.init(x0, drift);
        self.iterations = 0;
        self.polishes = (0, 0);
        let mut it = 0;
        let mut best_dual = f64::INFINITY;
        let mut last_alpha = 1.0;
        loop {
            let (r_dual, r_prim, gap_max, mu) = self.residuals(q_lin);
            if !(r_dual.is_finite() && r_prim.is_finite() && gap_max.is_finite()) {
                return Err(IpmFail::Numerical);
            }
            if r_prim <= self.tol_primal()
                && r_dual <= self.tol_dual()
                && gap_max <= self.tol
                && self.input_stationarity() <= self.tol_stationarity()
            {
                break;
            }
            // the active rows identified: polish them into the exact solution
            if gap_max <= POLISH_FROM_GAP && r_dual <= POLISH_FROM_DUAL {
                budget.charge(1).map_err(IpmFail::Budget)?;
                self.polishes.0 += 1;
                if self.polish(q_lin) {
                    self.polishes.1 += 1;
                    break;
                }
            }
            if it >= self.max_iter {
                return Err(IpmFail::Iterations);
            }
            // the precision of the Newton directions is lost (the row weights grew
            // beyond what the recursion resolves): the residual jumps or the steps
            // stall; further iterations would not certify
            best_dual = best_dual.min(r_dual);
            if r_dual > 1e3 * best_dual.max(self.tol_dual()) || last_alpha < 1e-6 {
                return Err(IpmFail::Numerical);
            }
            budget.charge(1).map_err(IpmFail::Budget)?;
            it += 1;
            if self.factor().is_none() {
                return Err(IpmFail::Numerical);
            }
            // predictor (affine scaling): r_c = t lambda
            for s in 0..self.n {
                for i in self.used_rows() {
                    self.rc[s][i] = self.t[s][i] * self.lam[s][i];
                }
            }
            self.newton(q_lin);
            let a_aff = self.step_length();
            let mut m_aff = 0.0;
            let mut count = 0.0;
            for s in 0..self.n {
                for i in self.used_rows() {
                    let ta = self.t[s][i] + a_aff * self.dt[s][i];
                    let la = self.lam[s][i] + a_aff * self.dlam[s][i];
                    m_aff += ta * la;
                    count += 1.0;
                }
            }
            m_aff /= count;
            let centering = (m_aff / mu).clamp(0.0, 1.0).powi(3);
            // corrector: r_c = t lambda + dt_aff dlambda_aff - sigma mu (`dt`, `dlam` still
            // hold the affine direction)
            for s in 0..self.n {
                for i in self.used_rows() {
                    self.rc[s][i] = self.t[s][i] * self.lam[s][i] + self.dt[s][i] * self.dlam[s][i]
                        - centering * mu;
                }
            }
            self.newton(q_lin);
            let alpha = (TO_BOUNDARY * self.step_length()).min(1.0);
            last_alpha = alpha;
            self.take_step(alpha);
        }
        self.iterations = it;
        // the applied plan: inputs projected onto the box, states rolled out exactly
        xs[0] = *x0;
        for s in 0..self.n {
            for v in self.u[s].iter_mut() {
                *v = v.clamp(self.du_lo, self.du_hi);
            }
            xs[s + 1] = self.a_mul(&xs[s]) + self.b * self.u[s] + drift;
        }
        Ok(it)
    }

    /// Primal tolerance (N, m/s, rad, rad/s).
    fn tol_primal(&self) -> f64 {
        1e-9
    }

    /// Absolute tolerance on the stationarity in the inputs: `1e-6 min(r)`, so that it
    /// alone moves the first move by at most 1e-6 N ([`Ipm::input_stationarity`]). The
    /// relative dual tolerance does not bound that when multipliers of the size of the
    /// soft rows' penalty (1e6) enter the stationarity.
    fn tol_stationarity(&self) -> f64 {
        1e-6 * self.r_diag.min()
    }

    /// Dual tolerance, relative to the largest term of each stationarity condition.
    fn tol_dual(&self) -> f64 {
        1e-9
    }

    /// Rows of a stage that exist (rotor rows, and 2 or 3 per state row).
    #[inline]
    fn used_rows(&self) -> impl Iterator<Item = usize> {
        let used = self.used;
        (0..self.n_used).map(move |n| used[n])
    }
}
