//! The sparse MPC quadratic program and its Clarabel solver, built once.
//!
//! Variables, stage by stage (`k = 0..N-1`):
//! `[du_k (4), x_{k+1} (12), sigma_{k+1} (1, soft vz only)]`, with `du = u - u_hover`
//! and `x` the state relative to the current reference position (or absolute).
//!
//! Constraints, Clarabel form `A z + s = b`:
//! * zero cone, `12 N` rows: `x_{k+1} - Ad x_k - Bd du_k = 0` (`x_0` moved into `b`);
//! * nonnegative cone, `8 N` rows: `du_k <= u_max - u_h`, `-du_k <= u_h - u_min`;
//! * nonnegative cone, vz rows for `k = 1..N`: soft `vz_k - sigma_k <= vz_max`,
//!   `-vz_k - sigma_k <= vz_max`, `-sigma_k <= 0` (3 rows), or hard (2 rows, no slack).
//!
//! The slack is stored scaled by the penalty, `w_k = soft_penalty * sigma_k` (cost units),
//! so its linear cost is 1 and the constraint coefficient `-1 / soft_penalty`: the same QP,
//! but `|q|` is no longer dominated by the penalty, and Clarabel's termination tests, which
//! are relative to `|q|`, stay tight on the inputs (measured, docs/mpc.md).
//!
//! Only `q` (reference preview) and the dynamics rows of `b` (`Ad x_0` in the first 12,
//! plus the drift `Ed d` of the offset-free option in every stage) change from step to
//! step; they are written in place with Clarabel's data-update API.

use crate::error::CtrlError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use quad_dyn::{MatA, MatB, NU, NX};

use super::settings::{MpcSettings, VzBound};

/// Where each variable block sits in the QP vector, and the row blocks of `A`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpLayout {
    /// Horizon `N`.
    pub horizon: usize,
    /// Variables per stage: 16, or 17 with the soft vz slack.
    pub stage: usize,
    /// The vertical-speed bound (none, hard, or soft with one slack per predicted step).
    pub vz: VzBound,
    /// Number of variables.
    pub n: usize,
    /// Number of equality (dynamics) rows, `12 N`; they come first in `A`.
    pub n_eq: usize,
    /// First rotor-bound row (`8 N` rows follow: `+du_i`, `-du_i` per input).
    pub rotor_row: usize,
    /// First vz row (3 rows per step when soft, 2 when hard, none without state constraints).
    pub vz_row: usize,
    /// Total number of rows `m`.
    pub m: usize,
}

impl QpLayout {
    /// Layout for the given settings.
    pub fn new(s: &MpcSettings) -> Self {
        let n_steps = s.horizon;
        let vz = s.vz_bound();
        let stage = NU + NX + usize::from(vz.is_soft());
        let vz_rows = match vz {
            VzBound::None => 0,
            VzBound::Hard { .. } => 2,
            VzBound::Soft { .. } => 3,
        };
        let n_eq = NX * n_steps;
        let rotor_row = n_eq;
        let vz_row = rotor_row + 2 * NU * n_steps;
        Self {
            horizon: n_steps,
            stage,
            vz,
            n: stage * n_steps,
            n_eq,
            rotor_row,
            vz_row,
            m: vz_row + vz_rows * n_steps,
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

    /// Index of the scaled slack `w_k = soft_penalty * sigma_k`, `k = 1..N` (soft vz only).
    #[inline]
    pub fn sigma(&self, k: usize) -> usize {
        (k - 1) * self.stage + NU + NX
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
        time_limit: s.time_limit,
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
            if l.has_vz() {
                let vz = l.x(k + 1) + 5;
                if l.soft() {
                    let r = l.vz_row + 3 * k;
                    let sg = l.sigma(k + 1);
                    let c = 1.0 / s.soft_penalty;
                    push(&mut at, r, vz, 1.0);
                    push(&mut at, r, sg, -c);
                    b[r] = s.vz_max;
                    push(&mut at, r + 1, vz, -1.0);
                    push(&mut at, r + 1, sg, -c);
                    b[r + 1] = s.vz_max;
                    push(&mut at, r + 2, sg, -1.0);
                    b[r + 2] = 0.0;
                } else {
                    let r = l.vz_row + 2 * k;
                    push(&mut at, r, vz, 1.0);
                    b[r] = s.vz_max;
                    push(&mut at, r + 1, vz, -1.0);
                    b[r + 1] = s.vz_max;
                }
            }
        }
        let a = CscMatrix::new_from_triplets(l.m, l.n, at.0, at.1, at.2);
        let mut q = vec![0.0; l.n];
        if l.soft() {
            for k in 1..=n_steps {
                q[l.sigma(k)] = 1.0;
            }
        }
        let cones = [
            SupportedConeT::ZeroConeT(l.n_eq),
            SupportedConeT::NonnegativeConeT(l.m - l.n_eq),
        ];
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings(s))
            .map_err(|e| CtrlError::SolverSetup(e.to_string()))?;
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
        })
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
