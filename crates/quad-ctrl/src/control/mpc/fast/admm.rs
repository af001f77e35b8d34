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
//! With the constraint rows `c_i' z` (rotor thrust deviations `du_{k,i}`, and `vz_k`),
//! their copies `w_i` and scaled duals `y_i`:
//! ```text
//! z    = argmin 1/2 z'Hz + g'z + sum_i sigma_i/2 (c_i'z - w_i + y_i/sigma_i)^2  s.t. dynamics
//! c~   = alpha c_i'z + (1 - alpha) w_i
//! w_i  = prox_i(c~ + y_i / sigma_i)      (clip to the box; for the soft vz bound the
//!                                          prox of rho * dist(., [-vz_max, vz_max]))
//! y_i += sigma_i (c~ - w_i)
//! ```
//! The `z` step is an LQR problem with weights `R + sigma_u I`, `Q + sigma_v e_vz e_vz'`,
//! and terminal `P + sigma_v e_vz e_vz'`: its (time-varying) Riccati gains are computed
//! once at setup, so each iteration is one affine backward pass and one rollout,
//! `O(N nx (nx + nu))`, without allocation.

use super::{Constraint, Side, StageModel, StepBudget, VzBound, VZ};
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
    vz: VzBound,
    sig_u: f64,
    sig_v: f64,
    alpha: f64,
    max_iter: usize,
    w_u: Vec<Input>,
    y_u: Vec<Input>,
    w_v: Vec<f64>,
    y_v: Vec<f64>,
    q: Vec<State>,
    s: Vec<Input>,
    p: Vec<State>,
    d: Vec<Input>,
    xs: Vec<State>,
    us: Vec<Input>,
    /// Row classification, rotors `4 k + i` then vz `4 N + k - 1`: 0 free, +-1 at the
    /// upper/lower bound, +-2 beyond a soft bound (its penalty active).
    /// The classification of every row at the last check (rotor rows `NU k + i`, then
    /// the vz rows `NU N + k - 1`).
    pattern: Vec<RowClass>,
    /// Whether the classification changed since the last [`Admm::guess`].
    moved: bool,
}

impl Admm {
    /// Cache the augmented Riccati gains for the rotor bounds `du_lo..du_hi` (N,
    /// relative to hover) and the vz bound `vz`. `sig_u` (per N^2) and `sig_v` (per
    /// (m/s)^2) are the ADMM penalties of the rotor and vz rows.
    pub(super) fn new(
        model: &StageModel<'_>,
        (du_lo, du_hi, vz): (f64, f64, VzBound),
        sig_u: f64,
        sig_v: f64,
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
        let mut q_aug = MatA::from_diagonal(q_diag);
        q_aug[(VZ, VZ)] += sig_v;
        let mut p = *p_term;
        p[(VZ, VZ)] += sig_v;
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
            vz,
            sig_u,
            sig_v,
            alpha: 1.6,
            max_iter,
            w_u: vec![Input::zeros(); n],
            y_u: vec![Input::zeros(); n],
            w_v: vec![0.0; n + 1],
            y_v: vec![0.0; n + 1],
            q: vec![State::zeros(); n + 1],
            s: vec![Input::zeros(); n],
            p: vec![State::zeros(); n + 1],
            d: vec![Input::zeros(); n],
            xs: vec![State::zeros(); n + 1],
            us: vec![Input::zeros(); n],
            pattern: vec![RowClass::Free; 5 * n],
            moved: false,
        })
    }

    /// The `z` step: the augmented LQR problem with the current `w`, `y`.
    fn z_step(&mut self, x0: &State, q_base: &[State], c: &State, vz_rows: bool) {
        let n = self.n;
        for (k, (q, qb)) in self.q.iter_mut().zip(q_base).enumerate() {
            *q = *qb;
            if vz_rows && k >= 1 {
                q[VZ] += self.y_v[k] - self.sig_v * self.w_v[k];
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
        let n = self.n;
        let (du_lo, du_hi) = (self.du_lo, self.du_hi);
        let (vz_rows, vz_max, rho) = match self.vz {
            VzBound::None => (false, f64::INFINITY, f64::INFINITY),
            VzBound::Hard { vz_max } => (true, vz_max, f64::INFINITY),
            VzBound::Soft { vz_max, rho } => (true, vz_max, rho),
        };
        if !resume {
            // start from hover (w = 0, inside every bound) with zero duals
            self.w_u.iter_mut().for_each(|w| *w = Input::zeros());
            self.y_u.iter_mut().for_each(|y| *y = Input::zeros());
            self.w_v.iter_mut().for_each(|w| *w = 0.0);
            self.y_v.iter_mut().for_each(|y| *y = 0.0);
            self.pattern.iter_mut().for_each(|p| *p = RowClass::Free);
            self.moved = true;
        }
        let (alpha, su, sv) = (self.alpha, self.sig_u, self.sig_v);
        let mut stable = 0;
        for it in 1..=budget {
            self.z_step(x0, q_base, drift, vz_rows);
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
            if vz_rows {
                for k in 1..=n {
                    let c = alpha * self.xs[k][VZ] + (1.0 - alpha) * self.w_v[k];
                    let v = c + self.y_v[k] / sv;
                    let reach = rho / sv;
                    let (w, cls) = if v > vz_max + reach {
                        (v - reach, RowClass::Beyond(Side::Upper))
                    } else if v > vz_max {
                        (vz_max, RowClass::AtBound(Side::Upper))
                    } else if v < -vz_max - reach {
                        (v + reach, RowClass::Beyond(Side::Lower))
                    } else if v < -vz_max {
                        (-vz_max, RowClass::AtBound(Side::Lower))
                    } else {
                        (v, RowClass::Free)
                    };
                    self.w_v[k] = w;
                    self.y_v[k] += sv * (c - w);
                    if check {
                        let idx = NU * n + k - 1;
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

    /// Whether the prediction changed since the last [`Admm::guess`] (a new guess is
    /// worth trying).
    pub(crate) fn moved(&self) -> bool {
        self.moved
    }

    /// Iteration limit per cold start.
    pub(crate) fn max_iter(&self) -> usize {
        self.max_iter
    }

    /// The predicted active set (into `active`, at most `cap` rows, rotor rows first) and
    /// the soft vz bounds predicted beyond their limit (into `relaxed`, index
    /// `k * stride`: the vz bound is state row 0 of `stride` rows; every other entry
    /// cleared). The predictor holds the rotor and vz rows only; the active-set
    /// iteration adds the tilt and rate rows the plan needs.
    pub(crate) fn guess(
        &mut self,
        active: &mut Vec<Constraint>,
        cap: usize,
        relaxed: &mut [Side],
        stride: usize,
    ) {
        let n = self.n;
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
        if !self.vz.is_some() {
            return;
        }
        for k in 1..=n {
            match self.pattern[NU * n + k - 1] {
                RowClass::AtBound(side) if active.len() < cap => {
                    active.push(Constraint::Row {
                        k,
                        row: 0,
                        upper: side == Side::Upper,
                    });
                }
                RowClass::Beyond(side) => relaxed[k * stride] = side,
                _ => {}
            }
        }
    }
}
