//! The Newton systems of the interior-point tier: the residuals and the certificate's
//! multipliers, the Joseph-form Riccati factorization with the row weights and the slack
//! elimination, and the predictor / corrector / refinement solves on it (module
//! documentation of [`super`]).

// Stage- and row-indexed numerics: the indices are the math's (s, i, j).
#![allow(clippy::needless_range_loop)]

use super::*;

impl Ipm {
    /// Primal residuals into `rp`, and the costates of the certificate into `nu`;
    /// returns (relative dual residual, primal residual, largest relative
    /// complementarity, mean `t lambda`).
    ///
    /// The costates are those that make the stationarity in every state exact,
    /// `nu_{k-1} = Q_k x_k + q_k + sum_j c_j (lambda_+ - lambda_-) + A' nu_k`, so the
    /// dual residual left is the stationarity in the inputs and in the slacks: the KKT
    /// conditions hold to it with these multipliers, whatever the iteration's numerics.
    pub(super) fn residuals(&mut self, q_lin: &[State]) -> (f64, f64, f64, f64) {
        let n = self.n;
        let mut r_prim: f64 = 0.0;
        let mut r_dual: f64 = 0.0;
        let mut gap_max: f64 = 0.0;
        let mut gap = 0.0;
        let mut count = 0.0;
        let mut next = State::zeros();
        for k in (1..=n).rev() {
            let s = k - 1;
            let lam = &self.lam[s];
            let mut v = self.q_mul(k, &self.x[k]) + q_lin[k];
            for j in 0..self.nr {
                let i = row_at(j);
                self.rows[j].axpy(lam[i] - lam[i + 1], &mut v);
            }
            if k < n {
                v += self.at_mul(&next);
            }
            self.nu[s] = v;
            next = v;
        }
        for s in 0..n {
            let (u, x, sg) = (&self.u[s], &self.x[s + 1], &self.sig[s]);
            let (t, lam) = (&self.t[s], &self.lam[s]);
            let rp = &mut self.rp[s];
            for i in 0..NU {
                rp[2 * i] = u[i] + t[2 * i] - self.du_hi;
                rp[2 * i + 1] = -u[i] + t[2 * i + 1] + self.du_lo;
            }
            for j in 0..self.nr {
                let i = row_at(j);
                let v = self.rows[j].dot(x);
                let sj = if self.soft[j] { sg[j] } else { 0.0 };
                rp[i] = v - sj + t[i] - self.bound[j];
                rp[i + 1] = -v - sj + t[i + 1] - self.bound[j];
                if self.soft[j] {
                    rp[i + 2] = -sj + t[i + 2];
                    let r = self.rho[j] - lam[i] - lam[i + 1] - lam[i + 2];
                    r_dual = r_dual.max(r.abs() / self.rho[j].max(1.0));
                }
            }
            // stationarity in du_s, relative to its largest term
            let bnu = self.bt * self.nu[s];
            for i in 0..NU {
                let (a, b, c) = (self.r_diag[i] * u[i], lam[2 * i] - lam[2 * i + 1], bnu[i]);
                let r = a + b + c;
                let scale = a
                    .abs()
                    .max(lam[2 * i])
                    .max(lam[2 * i + 1])
                    .max(c.abs())
                    .max(1.0);
                r_dual = r_dual.max(r.abs() / scale);
            }
        }
        for s in 0..n {
            for i in self.used_rows() {
                r_prim = r_prim.max(self.rp[s][i].abs());
                let g = self.t[s][i] * self.lam[s][i];
                // relative to the multiplier: an active row's slack, an inactive row's
                // multiplier (times its slack)
                gap_max = gap_max.max(g / self.lam[s][i].max(1.0));
                gap += g;
                count += 1.0;
            }
        }
        (r_dual, r_prim, gap_max, gap / count)
    }

    /// The largest absolute stationarity residual in the inputs,
    /// `|R u + lambda_up - lambda_lo + B' nu|` (with the costates of the last
    /// [`Ipm::residuals`]). The condensed cost is strongly convex in the inputs with
    /// modulus at least `min(r)`, so with every other KKT condition exact it bounds the
    /// distance of the plan's inputs to the optimum by itself over `min(r)`.
    pub(super) fn input_stationarity(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for s in 0..self.n {
            let bnu = self.bt * self.nu[s];
            let (u, lam) = (&self.u[s], &self.lam[s]);
            for i in 0..NU {
                let r = self.r_diag[i] * u[i] + lam[2 * i] - lam[2 * i + 1] + bnu[i];
                worst = worst.max(r.abs());
            }
        }
        worst
    }

    /// Factor the Newton system at the current iterate: row weights, the slack
    /// elimination and the Riccati recursion. `None` when a factor is not positive definite.
    pub(super) fn factor(&mut self) -> Option<()> {
        self.factor_with(Weights::Newton)
    }

    /// [`Ipm::factor`] with the row weights from `weights`: the Newton weights
    /// `lambda / t` (soft rows' slacks eliminated), or the polish's penalties (every row
    /// a hard row on its own, the slacks fixed; `polish.rs`).
    pub(super) fn factor_with(&mut self, weights: Weights) -> Option<()> {
        self.weights = weights;
        let n = self.n;
        let mut p = self.p_term;
        self.stage_weight(n, &mut p);
        for s in (0..n).rev() {
            let pb = p * self.b;
            let mut g = self.bt * pb;
            for i in 0..NU {
                let w = self.weight(s, 2 * i) + self.weight(s, 2 * i + 1);
                g[(i, i)] += self.r_diag[i] + w;
            }
            // Hm = B' P A = (P B)' A through the nonzeros of A
            let mut hm = Gain::zeros();
            for &(i, j, v) in &self.a_nz {
                for r in 0..NU {
                    hm[(r, j)] += pb[(i, r)] * v;
                }
            }
            let g = 0.5 * (g + g.transpose());
            let ginv = g.cholesky()?.inverse();
            let k = ginv * hm;
            self.ginv[s] = ginv;
            self.kk[s] = k;
            if s >= 1 {
                // Joseph form, P_s = Q~_s + (A - B K)' P (A - B K) + K' R~ K: a sum of
                // positive semidefinite terms, so rounding cannot make it indefinite when
                // a row weight is nearly infinite (the form Q~ + A'PA - Hm'K can: G then
                // loses its positive definiteness, measured on the recorded hard states;
                // docs/fastpath.md, "The polish", for the cheaper variants tried)
                let mut acl = -(self.b * k);
                for &(i, j, v) in &self.a_nz {
                    acl[(i, j)] += v;
                }
                let mut next = acl.transpose() * (p * acl);
                for i in 0..NU {
                    let w = self.r_diag[i] + self.weight(s, 2 * i) + self.weight(s, 2 * i + 1);
                    let row = k.row(i);
                    next += w * row.transpose() * row;
                }
                for i in 0..NX {
                    next[(i, i)] += self.q_diag[i];
                }
                self.stage_weight(s, &mut next);
                p = 0.5 * (next + next.transpose());
            }
        }
        Some(())
    }

    /// The Newton weight `lambda / t` of row `i` of stage `s`.
    #[inline]
    fn weight(&self, s: usize, i: usize) -> f64 {
        match self.weights {
            Weights::Newton => self.lam[s][i] / self.t[s][i],
            Weights::Polish => self.pw[s][i],
        }
    }

    /// Add the rows' weights of predicted step `k` (stage `k - 1`) to `m` and store the
    /// slack-elimination coefficients.
    fn stage_weight(&mut self, k: usize, m: &mut MatA) {
        let s = k - 1;
        for j in 0..self.nr {
            let i = row_at(j);
            let wp = self.weight(s, i);
            let wm = self.weight(s, i + 1);
            let (a, d, sum) = if self.soft[j] && self.weights == Weights::Newton {
                let w0 = self.weight(s, i + 2);
                let sum = wp + wm + w0;
                // W+ + W- - (W- - W+)^2 / sum, without the cancellation of large terms
                ((4.0 * wp * wm + (wp + wm) * w0) / sum, wm - wp, sum)
            } else {
                (wp + wm, 0.0, 1.0)
            };
            self.alpha[s][j] = a;
            self.delta[s][j] = d;
            self.s_sum[s][j] = sum;
            self.rows[j].rank_one(a, m);
        }
    }

    /// The step `(du, dx)` (homogeneous dynamics, `dx_0 = 0`) that minimizes the LQ
    /// problem of the current factorization with the gradients `gu` (inputs) and `gx`
    /// (states, index `k = 1..=N`): the backward affine pass and the forward rollout.
    pub(super) fn lq_pass(&mut self) {
        let n = self.n;
        let mut p = self.gx[n];
        for s in (0..n).rev() {
            let h = self.gu[s] + self.bt * p;
            self.d_ff[s] = -(self.ginv[s] * h);
            if s >= 1 {
                p = self.gx[s] + self.at_mul(&p) - self.kk[s].transpose() * h;
            }
        }
        self.dx[0] = State::zeros();
        for s in 0..n {
            let du = self.d_ff[s] - self.kk[s] * self.dx[s];
            self.du[s] = du;
            self.dx[s + 1] = self.a_mul(&self.dx[s]) + self.b * du;
        }
    }

    /// One Newton solve on the current factorization with the complementarity residual
    /// in `rc`: the step into `du`, `dx`, `dsig`, `dt`, `dlam`.
    pub(super) fn newton(&mut self, q_lin: &[State]) {
        self.newton_solve(q_lin, false);
        for _ in 0..REFINEMENTS {
            // iterative refinement: the dual residual the full step would leave (zero
            // for an exact direction; the rounding of the nearly infinite row weights
            // is not), solved again on the same factorization and added
            self.save_direction();
            self.trial_dual_residual(q_lin);
            self.newton_solve(q_lin, true);
            self.add_saved_direction();
        }
    }

    fn save_direction(&mut self) {
        self.du1.copy_from_slice(&self.du);
        self.dx1.copy_from_slice(&self.dx);
        self.dsig1.copy_from_slice(&self.dsig);
        self.dt1.copy_from_slice(&self.dt);
        self.dl1.copy_from_slice(&self.dlam);
    }

    fn add_saved_direction(&mut self) {
        for s in 0..self.n {
            self.du[s] += self.du1[s];
            self.dx[s + 1] += self.dx1[s + 1];
            for j in 0..R {
                self.dsig[s][j] += self.dsig1[s][j];
            }
            for i in 0..NI {
                self.dt[s][i] += self.dt1[s][i];
                self.dlam[s][i] += self.dl1[s][i];
            }
        }
    }

    /// The dual residual at the point a full step of the saved direction reaches, with
    /// the certificate's costates (stationarity in the states exact), into `res_u`,
    /// `res_sig`.
    fn trial_dual_residual(&mut self, q_lin: &[State]) {
        let n = self.n;
        let mut next = State::zeros();
        for k in (1..=n).rev() {
            let s = k - 1;
            let x = self.x[k] + self.dx1[k];
            let mut v = self.q_mul(k, &x) + q_lin[k];
            for j in 0..self.nr {
                let i = row_at(j);
                let lp = self.lam[s][i] + self.dl1[s][i];
                let lm = self.lam[s][i + 1] + self.dl1[s][i + 1];
                self.rows[j].axpy(lp - lm, &mut v);
                if self.soft[j] {
                    let l0 = self.lam[s][i + 2] + self.dl1[s][i + 2];
                    self.res_sig[s][j] = self.rho[j] - lp - lm - l0;
                }
            }
            if k < n {
                v += self.at_mul(&next);
            }
            let bnu = self.bt * v;
            for i in 0..NU {
                let u = self.u[s][i] + self.du1[s][i];
                let lu = self.lam[s][2 * i] + self.dl1[s][2 * i];
                let ll = self.lam[s][2 * i + 1] + self.dl1[s][2 * i + 1];
                self.res_u[s][i] = self.r_diag[i] * u + lu - ll + bnu[i];
            }
            next = v;
        }
    }

    /// The Newton solve proper: of the step (`refine == false`), or of the correction
    /// for the residual in `res_u`, `res_sig` (primal and complementarity residuals
    /// zero).
    fn newton_solve(&mut self, q_lin: &[State], refine: bool) {
        let n = self.n;
        // gradients with the row terms, slacks eliminated
        if refine {
            for s in 0..n {
                self.gu[s] = self.res_u[s];
                let k = s + 1;
                let mut gx = State::zeros();
                for j in 0..self.nr {
                    if self.soft[j] {
                        let gs = self.res_sig[s][j];
                        self.gsig[s][j] = gs;
                        self.rows[j].axpy(-self.delta[s][j] * gs / self.s_sum[s][j], &mut gx);
                    }
                }
                self.gx[k] = gx;
            }
        }
        for s in (0..n).filter(|_| !refine) {
            let (t, lam, rp, rc) = (&self.t[s], &self.lam[s], &self.rp[s], &self.rc[s]);
            let eff = |i: usize| lam[i] + (lam[i] * rp[i] - rc[i]) / t[i];
            let u = &self.u[s];
            for i in 0..NU {
                self.gu[s][i] = self.r_diag[i] * u[i] + eff(2 * i) - eff(2 * i + 1);
            }
            let k = s + 1;
            let mut gx = self.q_mul(k, &self.x[k]) + q_lin[k];
            for j in 0..self.nr {
                let i = row_at(j);
                self.rows[j].axpy(eff(i) - eff(i + 1), &mut gx);
                if self.soft[j] {
                    let gs = self.rho[j] - eff(i) - eff(i + 1) - eff(i + 2);
                    self.gsig[s][j] = gs;
                    self.rows[j].axpy(-self.delta[s][j] * gs / self.s_sum[s][j], &mut gx);
                }
            }
            self.gx[k] = gx;
        }
        self.lq_pass();
        // slacks, row slacks and multipliers
        let zero = [0.0; NI];
        for s in 0..n {
            let (t, lam) = (&self.t[s], &self.lam[s]);
            let (rp, rc) = if refine {
                (&zero, &zero)
            } else {
                (&self.rp[s], &self.rc[s])
            };
            let dt = &mut self.dt[s];
            let dl = &mut self.dlam[s];
            let du = &self.du[s];
            for i in 0..NU {
                dt[2 * i] = -rp[2 * i] - du[i];
                dt[2 * i + 1] = -rp[2 * i + 1] + du[i];
            }
            let dxk = &self.dx[s + 1];
            for j in 0..self.nr {
                let i = row_at(j);
                let cdx = self.rows[j].dot(dxk);
                if self.soft[j] {
                    let ds = -(self.gsig[s][j] + self.delta[s][j] * cdx) / self.s_sum[s][j];
                    self.dsig[s][j] = ds;
                    dt[i] = -rp[i] - cdx + ds;
                    dt[i + 1] = -rp[i + 1] + cdx + ds;
                    dt[i + 2] = -rp[i + 2] + ds;
                } else {
                    self.dsig[s][j] = 0.0;
                    dt[i] = -rp[i] - cdx;
                    dt[i + 1] = -rp[i + 1] + cdx;
                }
            }
            for n in 0..self.n_used {
                let i = self.used[n];
                dl[i] = (-rc[i] - lam[i] * dt[i]) / t[i];
            }
        }
    }
}
