//! Active-set predictor for cold starts: ADMM on the same QP over a cached, augmented
//! Riccati factorization (the splitting of OSQP, Stellato et al. 2020, with the
//! stage-wise factorization of TinyMPC, Nguyen et al. 2024).
//!
//! The primal-dual active-set iteration of [`super::FastMpc`] converges in a step or two
//! from a good guess (the previous step's set), but from far away it can wander: at the
//! first step of S1 at N = 200 about 200 bounds are active (full thrust, then `vz` riding
//! its limit for the rest of the horizon) and the iteration, started from the constraints
//! that the unconstrained plan violates, did not settle. ADMM always converges on a convex
//! QP; it is slow to reach high accuracy but identifies the active set early. Its guess is
//! then handed to the active-set iteration, which solves the QP exactly and checks KKT, so
//! nothing ADMM returns is trusted unchecked (the "polish" of OSQP).
//!
//! # Iteration (over-relaxed ADMM, `alpha`)
//! With the constraint rows `c_i' z` (rotor thrust deviations `du_{k,i}`, and every state
//! row `c_r' x_k` of the QP: vz, the tilt octagon's facets, the rate bounds), their
//! copies `w_i` and scaled duals `y_i`:
//! ```text
//! z    = argmin 1/2 z'Hz + g'z + sum_i sigma_i/2 (c_i'z - w_i + y_i/sigma_i)^2  s.t. dynamics
//! c~   = alpha c_i'z + (1 - alpha) w_i
//! w_i  = prox_i(c~ + y_i / sigma_i)      (clip to the box; for a soft row the
//!                                          prox of rho * dist(., [-b, b]))
//! y_i += sigma_i (c~ - w_i)
//! ```
//! The `z` step is an LQR problem with weights `R + sigma_u I`, `Q + sum_r sigma_r c_r c_r'`,
//! and terminal `P + sum_r sigma_r c_r c_r'`: its (time-varying) Riccati gains are
//! computed once at setup, so each iteration is one affine backward pass and one rollout,
//! `O(N nx (nx + nu))`, without allocation.
//!
//! Every state row is predicted, not only vz (issue 12): on the recorded hard states the
//! optimal active sets are mostly tilt facets and rate rows (at N = 50, of the states the
//! active-set tiers declined, 92 state rows against 15 rotor bounds on average, 80 % of
//! them tilt or rate rows), and a guess without them left the corrections to add them all
//! at once: sets beyond `max_active` or nearly inconsistent (docs/fastpath.md).

use super::rows::SparseRow;
use super::{Constraint, Side, StageModel, StateRows, StepBudget, MAX_STATE_ROWS};
use nalgebra::SMatrix;
use quad_dyn::{Input, MatA, MatB, State, NU, NX};

/// How the ADMM iterate classifies a constraint row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum RowClass {
    /// Inside its bounds.
    #[default]
    Free,
    /// At a bound (active), upper or lower.
    AtBound(Side),
    /// A soft bound's penalty is active: beyond the bound, upper or lower.
    Beyond(Side),
}

/// ADMM workspaces and the cached augmented Riccati gains.
#[derive(Debug, Clone)]
pub(crate) struct Admm {
    n: usize,
    a: MatA,
    b: MatB,
    at: MatA,
    bt: SMatrix<f64, NU, NX>,
    k: Vec<SMatrix<f64, NU, NX>>,
    kt: Vec<SMatrix<f64, NX, NU>>,
    ginv: Vec<SMatrix<f64, NU, NU>>,
    /// Augmented cost-to-go `P_k`, `k = 0..=N` (for the drift term `P_{k+1} c`).
    pk: Vec<MatA>,
    du_lo: f64,
    du_hi: f64,
    /// The state rows' functionals, bounds and penalties (infinite for a hard row).
    rows: [(SparseRow, f64, f64); MAX_STATE_ROWS],
    nr: usize,
    sig_u: f64,
    /// ADMM penalty per state row.
    sig_r: [f64; MAX_STATE_ROWS],
    alpha: f64,
    max_iter: usize,
    w_u: Vec<Input>,
    y_u: Vec<Input>,
    /// Copies and scaled duals of the state rows, index `k * nr + r` (`k = 1..=N`).
    w_r: Vec<f64>,
    y_r: Vec<f64>,
    q: Vec<State>,
    s: Vec<Input>,
    p: Vec<State>,
    d: Vec<Input>,
    xs: Vec<State>,
    us: Vec<Input>,
    /// The classification of every row at the last check (rotor rows `NU k + i`, then
    /// the state rows `NU N + (k - 1) nr + r`).
    pattern: Vec<RowClass>,
    /// Whether the classification changed since the last [`Admm::guess`].
    moved: bool,
    /// The iterate of a step that ran out of time or work, shifted by a stage: the next
    /// step's ADMM continues from it instead of from hover ([`Admm::carry`]).
    carried: bool,
}

impl Admm {
    /// Cache the augmented Riccati gains for the rotor bounds `du_lo..du_hi` (N,
    /// relative to hover) and the state rows `rows`. `sig_u` (per N^2) is the ADMM
    /// penalty of the rotor rows; a state row `c` gets `sigma c' P c` (the curvature of
    /// the cost-to-go along it, times `sigma`).
    pub(super) fn new(
        model: &StageModel<'_>,
        (du_lo, du_hi, state_rows): (f64, f64, &StateRows),
        sig_u: f64,
        sigma: f64,
        max_iter: usize,
    ) -> Option<Self> {
        let StageModel {
            a,
            b,
            q_diag,
            r_diag,
            p_term,
            horizon: n,
        } = *model;
        let mut k = vec![SMatrix::<f64, NU, NX>::zeros(); n];
        let mut ginv = vec![SMatrix::<f64, NU, NU>::zeros(); n];
        let mut pk = vec![MatA::zeros(); n + 1];
        let nr = state_rows.len();
        let mut rows = [(SparseRow::new(&State::zeros()), 0.0, 0.0); MAX_STATE_ROWS];
        let mut sig_r = [0.0; MAX_STATE_ROWS];
        let mut q_aug = MatA::from_diagonal(q_diag);
        let mut p = *p_term;
        for ((slot, sig), r) in rows
            .iter_mut()
            .zip(sig_r.iter_mut())
            .zip(state_rows.as_slice())
        {
            let c = SparseRow::new(&r.c);
            *sig = sigma * r.c.dot(&(p_term * r.c));
            if !(sig.is_finite() && *sig > 0.0) {
                // a zero row, or a terminal weight that is not positive definite
                return None;
            }
            c.rank_one(*sig, &mut q_aug);
            c.rank_one(*sig, &mut p);
            *slot = (c, r.bound, r.rho.unwrap_or(f64::INFINITY));
        }
        let r_aug = SMatrix::<f64, NU, NU>::from_diagonal(&r_diag.add_scalar(sig_u));
        pk[n] = p;
        for st in (0..n).rev() {
            let g = r_aug + b.transpose() * p * b;
            let gi = g.cholesky()?.inverse();
            let kk = gi * b.transpose() * p * a;
            let pn = q_aug + a.transpose() * p * (a - b * kk);
            p = 0.5 * (pn + pn.transpose());
            pk[st] = p;
            k[st] = kk;
            ginv[st] = gi;
        }
        let kt = k.iter().map(|m| m.transpose()).collect();
        Some(Self {
            n,
            a: *a,
            b: *b,
            at: a.transpose(),
            bt: b.transpose(),
            k,
            kt,
            ginv,
            pk,
            du_lo,
            du_hi,
            rows,
            nr,
            sig_u,
            sig_r,
            alpha: 1.6,
            max_iter,
            w_u: vec![Input::zeros(); n],
            y_u: vec![Input::zeros(); n],
            w_r: vec![0.0; (n + 1) * nr],
            y_r: vec![0.0; (n + 1) * nr],
            q: vec![State::zeros(); n + 1],
            s: vec![Input::zeros(); n],
            p: vec![State::zeros(); n + 1],
            d: vec![Input::zeros(); n],
            xs: vec![State::zeros(); n + 1],
            us: vec![Input::zeros(); n],
            pattern: vec![RowClass::Free; (NU + nr) * n],
            moved: false,
            carried: false,
        })
    }

    /// The `z` step: the augmented LQR problem with the current `w`, `y`.
    fn z_step(&mut self, x0: &State, q_base: &[State], c: &State) {
        let (n, nr) = (self.n, self.nr);
        for (k, (q, qb)) in self.q.iter_mut().zip(q_base).enumerate() {
            *q = *qb;
            if k >= 1 {
                for r in 0..nr {
                    let j = k * nr + r;
                    self.rows[r]
                        .0
                        .axpy(self.y_r[j] - self.sig_r[r] * self.w_r[j], q);
                }
            }
        }
        for ((s, y), w) in self.s.iter_mut().zip(&self.y_u).zip(&self.w_u) {
            *s = y - w * self.sig_u;
        }
        self.p[n] = self.q[n];
        for k in (0..n).rev() {
            // drift c: the gradient of the cost-to-go at A x + B u + c is p + P c
            let pt = self.p[k + 1] + self.pk[k + 1] * c;
            let h = self.bt * pt + self.s[k];
            self.d[k] = -(self.ginv[k] * h);
            self.p[k] = self.q[k] + self.at * pt - self.kt[k] * h;
        }
        self.xs[0] = *x0;
        for k in 0..n {
            let u = self.d[k] - self.k[k] * self.xs[k];
            self.us[k] = u;
            self.xs[k + 1] = self.a * self.xs[k] + self.b * u + c;
        }
    }

    /// Run ADMM from `x0` on the QP whose linear state terms are `q_base` (`k = 0..=N`)
    /// and whose prediction has the constant drift `drift`,
    /// from zero duals (`resume == false`) or from where the last call stopped. Stops when
    /// the row classification has not changed over three checks (one every ten
    /// iterations), or after `budget` iterations, or when `limit`'s deadline has passed
    /// (read after every iteration). Returns the iterations made and whether the deadline passed.
    pub(crate) fn run(
        &mut self,
        x0: &State,
        q_base: &[State],
        drift: &State,
        resume: bool,
        budget: usize,
        limit: &StepBudget,
    ) -> (usize, bool) {
        let (n, nr) = (self.n, self.nr);
        let (du_lo, du_hi) = (self.du_lo, self.du_hi);
        let resume = resume || core::mem::take(&mut self.carried);
        if !resume {
            // start from hover (w = 0, inside every bound) with zero duals
            self.w_u.iter_mut().for_each(|w| *w = Input::zeros());
            self.y_u.iter_mut().for_each(|y| *y = Input::zeros());
            self.w_r.iter_mut().for_each(|w| *w = 0.0);
            self.y_r.iter_mut().for_each(|y| *y = 0.0);
            self.pattern.iter_mut().for_each(|p| *p = RowClass::Free);
            self.moved = true;
        }
        let (alpha, su) = (self.alpha, self.sig_u);
        let mut stable = 0;
        for it in 1..=budget {
            self.z_step(x0, q_base, drift);
            let check = it % 10 == 0;
            let mut changed = false;
            for k in 0..n {
                for i in 0..NU {
                    let c = alpha * self.us[k][i] + (1.0 - alpha) * self.w_u[k][i];
                    let v = c + self.y_u[k][i] / su;
                    let (w, cls) = if v > du_hi {
                        (du_hi, RowClass::AtBound(Side::Upper))
                    } else if v < du_lo {
                        (du_lo, RowClass::AtBound(Side::Lower))
                    } else {
                        (v, RowClass::Free)
                    };
                    self.w_u[k][i] = w;
                    self.y_u[k][i] += su * (c - w);
                    if check {
                        let idx = NU * k + i;
                        changed |= self.pattern[idx] != cls;
                        self.pattern[idx] = cls;
                    }
                }
            }
            for k in 1..=n {
                for r in 0..nr {
                    let (row, bound, rho) = self.rows[r];
                    let sv = self.sig_r[r];
                    let j = k * nr + r;
                    let c = alpha * row.dot(&self.xs[k]) + (1.0 - alpha) * self.w_r[j];
                    let v = c + self.y_r[j] / sv;
                    let reach = rho / sv;
                    let (w, cls) = if v > bound + reach {
                        (v - reach, RowClass::Beyond(Side::Upper))
                    } else if v > bound {
                        (bound, RowClass::AtBound(Side::Upper))
                    } else if v < -bound - reach {
                        (v + reach, RowClass::Beyond(Side::Lower))
                    } else if v < -bound {
                        (-bound, RowClass::AtBound(Side::Lower))
                    } else {
                        (v, RowClass::Free)
                    };
                    self.w_r[j] = w;
                    self.y_r[j] += sv * (c - w);
                    if check {
                        let idx = NU * n + (k - 1) * nr + r;
                        changed |= self.pattern[idx] != cls;
                        self.pattern[idx] = cls;
                    }
                }
            }
            if check {
                self.moved |= changed;
                stable = if changed { 0 } else { stable + 1 };
                if stable >= 3 {
                    return (it, false);
                }
            }
            // every iteration: a clock read (tens of ns) against an iteration of
            // O(N nx (nx + nu)) flops (about 25 us at N = 50)
            if limit.expired() {
                return (it, true);
            }
        }
        (budget, false)
    }

    /// Keep the current iterate for the next step, which continues from it (called when
    /// a step's deadline or work budget ran out after ADMM ran). Shifted by one stage at
    /// [`Admm::shift_carried`].
    pub(crate) fn carry(&mut self) {
        self.carried = true;
    }

    /// At the start of a step: shift a carried iterate by one stage (the last stage
    /// repeats), as the active set is shifted; nothing when none is carried.
    pub(crate) fn shift_carried(&mut self) {
        if !self.carried {
            return;
        }
        let (n, nr) = (self.n, self.nr);
        for v in [&mut self.w_u, &mut self.y_u] {
            v.copy_within(1..n, 0);
        }
        for v in [&mut self.w_r, &mut self.y_r] {
            v.copy_within(2 * nr..(n + 1) * nr, nr);
        }
        self.pattern.copy_within(NU..NU * n, 0);
        self.pattern.copy_within(NU * n + nr..(NU + nr) * n, NU * n);
        self.moved = true;
    }

    /// Forget a carried iterate (the step was answered without ADMM).
    pub(crate) fn drop_carried(&mut self) {
        self.carried = false;
    }

    /// Whether the prediction changed since the last [`Admm::guess`] (a new guess is
    /// worth trying).
    pub(crate) fn moved(&self) -> bool {
        self.moved
    }

    /// Iteration limit per cold start.
    pub(crate) fn max_iter(&self) -> usize {
        self.max_iter
    }

    /// The predicted active set (into `active`, at most `cap` rows, rotor rows first,
    /// then the state rows in stage order) and the soft rows predicted beyond their
    /// bound (into `relaxed`, index `k * nr + r`; every other entry cleared).
    pub(crate) fn guess(&mut self, active: &mut Vec<Constraint>, cap: usize, relaxed: &mut [Side]) {
        let (n, nr) = (self.n, self.nr);
        self.moved = false;
        active.clear();
        relaxed.iter_mut().for_each(|r| *r = Side::None);
        for k in 0..n {
            for i in 0..NU {
                if let RowClass::AtBound(side) = self.pattern[NU * k + i] {
                    if active.len() < cap {
                        active.push(Constraint::Rotor {
                            k,
                            i,
                            upper: side == Side::Upper,
                        });
                    }
                }
            }
        }
        for k in 1..=n {
            for r in 0..nr {
                match self.pattern[NU * n + (k - 1) * nr + r] {
                    RowClass::AtBound(side) if active.len() < cap => {
                        active.push(Constraint::Row {
                            k,
                            row: r,
                            upper: side == Side::Upper,
                        });
                    }
                    RowClass::Beyond(side) => relaxed[k * nr + r] = side,
                    _ => {}
                }
            }
        }
    }
}
