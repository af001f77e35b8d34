//! The sparse MPC quadratic program and its Clarabel solver, built once.
//!
//! Variables, stage by stage (`k = 0..N-1`):
//! `[du_k (4), x_{k+1} (12), sigma_{k+1, j} (one per soft state row j)]`, with
//! `du = u - u_hover` and `x` the state relative to the current reference position (or
//! absolute).
//!
//! Constraints, Clarabel form `A z + s = b`:
//! * zero cone, `12 N` rows: `x_{k+1} - Ad x_k - Bd du_k = 0` (`x_0` moved into `b`);
//! * nonnegative cone, `8 N` rows: `du_k <= u_max - u_h`, `-du_k <= u_h - u_min`;
//! * nonnegative cone, the state rows ([`super::StateRow`]: vz, tilt) of each predicted
//!   step `k = 1..N`, stage by stage, row by row: soft `c' x_k - sigma_k <= b`,
//!   `-c' x_k - sigma_k <= b`, `-sigma_k <= 0` (3 rows), or hard (2 rows, no slack).
//!
//! A slack is stored scaled by its penalty, `w_k = rho * sigma_k` (cost units), so its
//! linear cost is 1 and the constraint coefficient `-1 / rho`: the same QP, but `|q|` is
//! no longer dominated by the penalty, and Clarabel's termination tests, which are
//! relative to `|q|`, stay tight on the inputs (measured, docs/mpc.md).
//!
//! Only `q` (reference preview) and the dynamics rows of `b` (`Ad x_0` in the first 12,
//! plus the drift `Ed d` of the offset-free option in every stage) change from step to
//! step; they are written in place with Clarabel's data-update API.

use crate::error::CtrlError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultInfo, DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use quad_dyn::{MatA, MatB, NU, NX};
use std::sync::atomic::{AtomicU32, AtomicU64, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::Instant;

use super::settings::MpcSettings;
use super::state_rows::{StateRows, VzBound};

/// Where each variable block sits in the QP vector, and the row blocks of `A`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpLayout {
    /// Horizon `N`.
    pub horizon: usize,
    /// Variables per stage: 16, plus one per soft state row.
    pub stage: usize,
    /// The state bounds, in order.
    pub rows: StateRows,
    /// The vertical-speed bound among them (none, hard or soft).
    pub vz: VzBound,
    /// Number of variables.
    pub n: usize,
    /// Number of equality (dynamics) rows, `12 N`; they come first in `A`.
    pub n_eq: usize,
    /// First rotor-bound row (`8 N` rows follow: `+du_i`, `-du_i` per input).
    pub rotor_row: usize,
    /// First state-bound row (`rows_per_stage` rows per predicted step follow).
    pub vz_row: usize,
    /// Constraint rows of the state bounds per predicted step (3 per soft row, 2 per hard).
    pub rows_per_stage: usize,
    /// Total number of rows `m`.
    pub m: usize,
}

impl QpLayout {
    /// Layout for the given settings.
    pub fn new(s: &MpcSettings) -> Self {
        let n_steps = s.horizon;
        let rows = s.state_rows();
        let stage = NU + NX + rows.soft_count();
        let rows_per_stage = rows
            .as_slice()
            .iter()
            .map(|r| if r.is_soft() { 3 } else { 2 })
            .sum::<usize>();
        let n_eq = NX * n_steps;
        let rotor_row = n_eq;
        let vz_row = rotor_row + 2 * NU * n_steps;
        Self {
            horizon: n_steps,
            stage,
            rows,
            vz: rows.vz_bound(),
            n: stage * n_steps,
            n_eq,
            rotor_row,
            vz_row,
            rows_per_stage,
            m: vz_row + rows_per_stage * n_steps,
        }
    }

    /// Index of `du_k`, `k = 0..N-1`.
    #[inline]
    pub fn u(&self, k: usize) -> usize {
        k * self.stage
    }

    /// Index of the predicted state `x_k`, `k = 1..N`.
    #[inline]
    pub fn x(&self, k: usize) -> usize {
        (k - 1) * self.stage + NU
    }

    /// Index of the scaled slack `w = rho * sigma` of the `j`-th soft row (counting soft
    /// rows only) at predicted step `k = 1..N`.
    #[inline]
    pub fn slack(&self, k: usize, j: usize) -> usize {
        (k - 1) * self.stage + NU + NX + j
    }

    /// Index of the scaled vz slack `w_k = soft_penalty * sigma_k`, `k = 1..N` (soft vz
    /// only; vz is the first state row).
    #[inline]
    pub fn sigma(&self, k: usize) -> usize {
        self.slack(k, 0)
    }

    /// First QP row of state row `j` at predicted step `k = 1..N` (its `+` row; then
    /// its `-` row, and for a soft row the slack-sign row).
    pub fn state_row(&self, k: usize, j: usize) -> usize {
        let before: usize = self.rows.as_slice()[..j]
            .iter()
            .map(|r| if r.is_soft() { 3 } else { 2 })
            .sum();
        self.vz_row + self.rows_per_stage * (k - 1) + before
    }

    /// Whether QP row `r` is the slack-sign row `-sigma <= 0` of a soft state row.
    pub fn is_slack_sign_row(&self, r: usize) -> bool {
        if r < self.vz_row || r >= self.m {
            return false;
        }
        let mut off = (r - self.vz_row) % self.rows_per_stage.max(1);
        for row in self.rows.as_slice() {
            let len = if row.is_soft() { 3 } else { 2 };
            if off < len {
                return row.is_soft() && off == 2;
            }
            off -= len;
        }
        false
    }

    /// Whether there is a vz bound at all.
    #[inline]
    pub fn has_vz(&self) -> bool {
        self.vz.is_some()
    }

    /// Whether the vz bound is soft (one slack per predicted step).
    #[inline]
    pub fn soft(&self) -> bool {
        self.vz.is_soft()
    }
}

/// The QP data we keep unscaled (Clarabel keeps an equilibrated copy) and the solver.
pub(crate) struct ClarabelQp {
    pub layout: QpLayout,
    pub p: CscMatrix<f64>,
    pub a: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
    pub solver: DefaultSolver<f64>,
    /// The per-solve time and iteration limit, read by Clarabel's termination callback
    /// (changing Clarabel's settings per solve would clone them, which allocates).
    limit: Arc<SolveLimit>,
    /// Wall-clock time of the fastest solve that ended `Solved` (s; infinity before one).
    fastest_solve: f64,
    /// Fastest start observed (s; infinity before one): the time from the start of a
    /// solve to its first iteration check (equilibration, the KKT factorization and
    /// the starting point), which no solve can skip.
    fastest_start: f64,
}

/// The limit of one Clarabel solve, shared with its termination callback.
#[derive(Debug, Default)]
struct SolveLimit {
    /// Time allowed (s, `f64` bits; since the start of `solve`).
    time_bits: AtomicU64,
    /// Iterations allowed.
    max_iter: AtomicU32,
    /// Which limit stopped the solve: 0 none, 1 time, 2 iterations.
    hit: AtomicU8,
    /// Time of the first iteration check of the current solve (s, `f64` bits;
    /// infinity until it happens).
    start_bits: AtomicU64,
}

/// Which limit of [`ClarabelQp::solve_within`] stopped Clarabel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum LimitHit {
    /// Neither (Clarabel's own status stands).
    None,
    /// The time allowed.
    Time,
    /// The iterations allowed.
    Iterations,
}

/// Map a matrix entry into triplets, skipping exact zeros (P stays truly sparse).
fn push(tr: &mut (Vec<usize>, Vec<usize>, Vec<f64>), i: usize, j: usize, v: f64) {
    if v != 0.0 {
        tr.0.push(i);
        tr.1.push(j);
        tr.2.push(v);
    }
}

/// Clarabel settings for the MPC: presolve and zero-dropping off (required for data
/// updates), quiet, tolerances from [`MpcSettings`].
pub(crate) fn clarabel_settings(s: &MpcSettings) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        max_iter: s.max_iter,
        tol_gap_abs: s.tol,
        tol_gap_rel: s.tol,
        tol_feas: s.tol,
        tol_ktratio: s.tol_ktratio,
        iterative_refinement_enable: s.iterative_refinement,
        ..DefaultSettings::default()
    }
}

impl ClarabelQp {
    /// Build `P`, `A`, `b` and the solver. `p_term` is the terminal weight (DARE);
    /// `du_lo`, `du_hi` the rotor bounds relative to hover (N).
    pub fn new(
        s: &MpcSettings,
        ad: &MatA,
        bd: &MatB,
        p_term: &MatA,
        du_lo: f64,
        du_hi: f64,
    ) -> Result<Self, CtrlError> {
        let l = QpLayout::new(s);
        let n_steps = l.horizon;
        // P: upper triangle.
        let mut pt = (Vec::new(), Vec::new(), Vec::new());
        // Entries of the terminal block below this are numerical noise of the DARE.
        let p_floor = 1e-14 * p_term.amax();
        for k in 0..n_steps {
            for i in 0..NU {
                push(&mut pt, l.u(k) + i, l.u(k) + i, s.r[i]);
            }
            let xk = l.x(k + 1);
            if k + 1 < n_steps {
                for i in 0..NX {
                    push(&mut pt, xk + i, xk + i, s.q[i]);
                }
            } else {
                for j in 0..NX {
                    for i in 0..=j {
                        let v = p_term[(i, j)];
                        if v.abs() > p_floor {
                            push(&mut pt, xk + i, xk + j, v);
                        }
                    }
                }
            }
        }
        let p = CscMatrix::new_from_triplets(l.n, l.n, pt.0, pt.1, pt.2);

        let mut at = (Vec::new(), Vec::new(), Vec::new());
        let mut b = vec![0.0; l.m];
        for k in 0..n_steps {
            let row = NX * k;
            let x_next = l.x(k + 1);
            for i in 0..NX {
                push(&mut at, row + i, x_next + i, 1.0);
                if k > 0 {
                    let xk = l.x(k);
                    for j in 0..NX {
                        push(&mut at, row + i, xk + j, -ad[(i, j)]);
                    }
                }
                for j in 0..NU {
                    push(&mut at, row + i, l.u(k) + j, -bd[(i, j)]);
                }
            }
            for i in 0..NU {
                let r = l.rotor_row + 2 * NU * k + 2 * i;
                push(&mut at, r, l.u(k) + i, 1.0);
                b[r] = du_hi;
                push(&mut at, r + 1, l.u(k) + i, -1.0);
                b[r + 1] = -du_lo;
            }
            let mut soft_j = 0;
            for (j, row) in l.rows.as_slice().iter().enumerate() {
                let r = l.state_row(k + 1, j);
                let xk = l.x(k + 1);
                for i in 0..NX {
                    push(&mut at, r, xk + i, row.c[i]);
                    push(&mut at, r + 1, xk + i, -row.c[i]);
                }
                b[r] = row.bound;
                b[r + 1] = row.bound;
                if let Some(rho) = row.rho {
                    let sg = l.slack(k + 1, soft_j);
                    soft_j += 1;
                    let c = 1.0 / rho;
                    push(&mut at, r, sg, -c);
                    push(&mut at, r + 1, sg, -c);
                    push(&mut at, r + 2, sg, -1.0);
                    b[r + 2] = 0.0;
                }
            }
        }
        let a = CscMatrix::new_from_triplets(l.m, l.n, at.0, at.1, at.2);
        let mut q = vec![0.0; l.n];
        for k in 1..=n_steps {
            for j in 0..l.rows.soft_count() {
                q[l.slack(k, j)] = 1.0;
            }
        }
        let cones = [
            SupportedConeT::ZeroConeT(l.n_eq),
            SupportedConeT::NonnegativeConeT(l.m - l.n_eq),
        ];
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings(s))
            .map_err(|e| CtrlError::SolverSetup(e.to_string()))?;
        let limit = Arc::new(SolveLimit {
            time_bits: AtomicU64::new(f64::INFINITY.to_bits()),
            max_iter: AtomicU32::new(u32::MAX),
            hit: AtomicU8::new(0),
            start_bits: AtomicU64::new(f64::INFINITY.to_bits()),
        });
        let shared = Arc::clone(&limit);
        solver.set_termination_callback(move |info: &DefaultInfo<f64>| {
            if info.iterations == 0 {
                shared
                    .start_bits
                    .store(info.solve_time.to_bits(), Ordering::Relaxed);
            }
            if info.solve_time > f64::from_bits(shared.time_bits.load(Ordering::Relaxed)) {
                shared.hit.store(1, Ordering::Relaxed);
                true
            } else if info.iterations >= shared.max_iter.load(Ordering::Relaxed) {
                shared.hit.store(2, Ordering::Relaxed);
                true
            } else {
                false
            }
        });
        if !solver.is_data_update_allowed() {
            return Err(CtrlError::SolverSetup(
                "Clarabel refuses data updates for this problem".into(),
            ));
        }
        Ok(Self {
            layout: l,
            p,
            a,
            q,
            b,
            solver,
            limit,
            fastest_solve: f64::INFINITY,
            fastest_start: f64::INFINITY,
        })
    }

    /// [`ClarabelQp::solve`] within `time` seconds and `max_iter` iterations (beyond
    /// Clarabel's own settings), and which of them stopped it.
    pub fn solve_within(&mut self, time: f64, max_iter: u32) -> (SolverStatus, LimitHit) {
        self.limit
            .time_bits
            .store(time.to_bits(), Ordering::Relaxed);
        self.limit.max_iter.store(max_iter, Ordering::Relaxed);
        self.limit.hit.store(0, Ordering::Relaxed);
        self.limit
            .start_bits
            .store(f64::INFINITY.to_bits(), Ordering::Relaxed);
        let start = Instant::now();
        let status = self.solve();
        if status == SolverStatus::Solved {
            self.fastest_solve = self.fastest_solve.min(start.elapsed().as_secs_f64());
        }
        let started = f64::from_bits(self.limit.start_bits.load(Ordering::Relaxed));
        self.fastest_start = self.fastest_start.min(started);
        let hit = match (status, self.limit.hit.load(Ordering::Relaxed)) {
            (SolverStatus::CallbackTerminated, 1) => LimitHit::Time,
            (SolverStatus::CallbackTerminated, 2) => LimitHit::Iterations,
            _ => LimitHit::None,
        };
        (status, hit)
    }

    /// Wall-clock time of the fastest solve so far that ended `Solved` (s), `None`
    /// before the first: a lower bound, as far as observed, on the time a solve that
    /// finishes takes on this machine and problem.
    pub fn fastest_solve(&self) -> Option<f64> {
        self.fastest_solve.is_finite().then_some(self.fastest_solve)
    }

    /// The shortest time a solve needs to finish, as far as observed (s; 0 before any
    /// call): the fastest finished solve, else the fastest start (a solve that never
    /// finished still had to start).
    pub fn shortest_possible_solve(&self) -> f64 {
        if self.fastest_solve.is_finite() {
            self.fastest_solve
        } else if self.fastest_start.is_finite() {
            self.fastest_start
        } else {
            0.0
        }
    }

    /// Push the current `q` and `b` into the solver and solve. Allocation-free on our side.
    pub fn solve(&mut self) -> SolverStatus {
        if self.solver.update_q(&self.q).is_err() || self.solver.update_b(&self.b).is_err() {
            // Cannot happen: sizes are fixed and updates were checked allowed at setup.
            return SolverStatus::NumericalError;
        }
        self.solver.solve();
        self.solver.solution.status
    }
}
