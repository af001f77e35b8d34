//! The polish of the interior-point tier: from an iterate that has identified the active
//! rows but whose slacks are not yet zero (the Newton directions lose their precision
//! when the row weights `lambda / t` grow beyond about 1e9, measured on the recorded
//! hard states: the dual residual jumps from 1e-11 to 1 at `mu` near 1e-9), the exact
//! solution on that active set by the method of multipliers, then the tier's own
//! certificate on it.
//!
//! # The method
//! Every row the iterate holds active (`lambda > t`) becomes an equality `a' z = h`
//! penalized by `W / 2 (a' z - h)^2` beside its multiplier estimate `y` (the iterate's
//! `lambda`); every relaxed soft row (its slack away from 0) adds its penalty's gradient
//! `rho c` to the cost; the other rows are dropped. One Riccati factorization with the
//! fixed weights `W` ([`Weights::Polish`]) serves every solve: each solve is the exact
//! minimizer of that augmented Lagrangian (the problem is quadratic), and
//! `y <- y + W (a' z - h)` makes the Lagrangian's stationarity exact at it. The
//! violation of the active rows shrinks by about `1 / (1 + W a' H^-1 a)` per solve
//! (method of multipliers); the solves stop when it is below [`POLISH_VIOLATION`].
//!
//! # The certificate
//! The polished point is written into the iterate (each row's slack `t = h - a' z`,
//! multipliers `y` on the active rows, 0 on the others, `rho` on a relaxed soft row's
//! violated side, the soft rows' third multiplier `rho - y+ - y-`) and checked by the
//! tier's own residuals ([`Ipm::residuals`], [`Ipm::input_stationarity`]) and signs:
//! every slack and multiplier nonnegative to the tolerances. A point that passes is a KKT point of the QP to the
//! tolerances, the same certificate as the interior point's; one that does not (an
//! active row whose multiplier turns negative, a dropped row that the polished plan
//! violates) is discarded and the interior point goes on from its saved iterate.

// Stage- and row-indexed numerics: the indices are the math's (s, i, j).
#![allow(clippy::needless_range_loop)]

use super::*;

/// The polish's penalty `W` on every active row (per N^2 for rotor rows, per unit^2 of
/// the row for state rows).
const POLISH_PENALTY: f64 = 1e6;

/// Most solves of one polish.
const POLISH_SOLVES: usize = 20;

/// Largest violation of an active row at which the solves stop (N, m/s, rad, rad/s).
const POLISH_VIOLATION: f64 = 1e-11;

/// Ratio of multiplier to slack (or slack to multiplier) that classifies a row.
const POLISH_DECISIVE: f64 = 100.0;

/// Multiplier and slack below which a row counts as weakly active.
const POLISH_DEGENERATE: f64 = 1e-7;

/// Refinement passes after the conjugate gradients.
const POLISH_REFINEMENTS: usize = 2;

/// Most rows the iterate may leave undecided when a polish is tried.
const POLISH_AMBIGUOUS: usize = 16;

/// Class corrections of one polish (each one factorization and its solves).
const POLISH_CORRECTIONS: usize = 2;

/// Which weights the Riccati factorization takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Weights {
    /// The interior point's Newton weights `lambda / t`, soft rows' slacks eliminated.
    Newton,
    /// The polish's penalties `pw` (each row a hard row, slacks fixed).
    Polish,
}

impl Ipm {
    /// Try to polish the current iterate into a certified KKT point: `true` when it
    /// certifies (the iterate then holds it), else the iterate is restored and `false`.
    pub(super) fn polish(&mut self, q_lin: &[State]) -> bool {
        if self.ambiguous_rows() > POLISH_AMBIGUOUS {
            return false;
        }
        self.save_iterate();
        self.classify();
        let mut ok = false;
        for _ in 0..=POLISH_CORRECTIONS {
            if self.factor_with(Weights::Polish).is_none() {
                break;
            }
            self.solve_active_set(q_lin);
            match self.correct_classes() {
                Some(0) => {
                    ok = self.certify(q_lin);
                    break;
                }
                Some(_) => {}
                None => break,
            }
        }
        if !ok {
            self.restore_iterate();
            // the residuals (and costates) of the restored iterate, for its next step
            let _ = self.residuals(q_lin);
        }
        self.weights = Weights::Newton;
        ok
    }

    /// The exact solution on the current classes: the minimizer of the augmented
    /// Lagrangian at the current multipliers, then conjugate gradients on the
    /// multipliers (the dual operator `C H_W^-1 C'`, one [`Ipm::lq_pass`] each) until
    /// the active rows hold to [`POLISH_VIOLATION`]; the multipliers of the
    /// Lagrangian's exact stationarity into `py`.
    fn solve_active_set(&mut self, q_lin: &[State]) {
        self.polish_gradient(q_lin);
        self.lq_pass();
        self.move_point(1.0);
        let (mut rr, mut worst) = self.violations();
        let mut solves = 1;
        while worst > POLISH_VIOLATION && solves < POLISH_SOLVES {
            solves += 1;
            self.dual_gradient();
            self.lq_pass();
            let p_mp = self.dual_curvature();
            if !(p_mp > 0.0 && p_mp.is_finite()) {
                break;
            }
            let a = rr / p_mp;
            self.move_point(a);
            let (next, w) = self.dual_step(a);
            worst = w;
            let beta = next / rr;
            rr = next;
            for s in 0..self.n {
                for i in self.used_rows() {
                    self.cg_p[s][i] = self.cg_r[s][i] + beta * self.cg_p[s][i];
                }
            }
        }
        self.update_multipliers();
        // iterative refinement of the stationarity: the rounding of the solves above is
        // amplified by `W`; each pass solves the augmented Lagrangian again at the
        // updated multipliers, from a gradient as small as what is left
        for _ in 0..POLISH_REFINEMENTS {
            self.polish_gradient(q_lin);
            self.lq_pass();
            self.move_point(1.0);
            self.update_multipliers();
        }
    }

    /// The primal-dual active-set correction of the classes on the polished point: an
    /// active row whose multiplier is negative is dropped, a dropped row the point
    /// violates becomes active. Returns the number of changes, or `None` when a soft row
    /// changes between relaxed and held (left to the interior point).
    fn correct_classes(&mut self) -> Option<usize> {
        let (tp, td) = (self.tol_primal(), self.tol_dual());
        let mut changes = 0;
        for s in 0..self.n {
            let r = self.row_values(s);
            for j in 0..self.nr {
                let i = row_at(j);
                let rel = self.rel[s][j];
                if rel != 0.0 {
                    // relaxed: it must stay violated on its side (slack >= 0)
                    let sigma = if rel > 0.0 { r[i] } else { r[i + 1] };
                    if sigma < -tp {
                        return None;
                    }
                } else if self.soft[j] && self.py[s][i] + self.py[s][i + 1] > self.rho[j] + td {
                    // held at its bound beyond its penalty: it should be relaxed
                    return None;
                }
            }
            let (pw, py) = (&mut self.pw[s], &mut self.py[s]);
            for n in 0..self.n_used {
                let i = self.used[n];
                let relaxed = i >= 2 * NU && self.rel[s][(i - 2 * NU) / 3] != 0.0;
                let slack_row = i >= 2 * NU && (i - 2 * NU) % 3 == 2;
                if relaxed || slack_row {
                    continue;
                }
                if pw[i] > 0.0 && py[i] < -td {
                    pw[i] = 0.0;
                    py[i] = 0.0;
                    changes += 1;
                } else if pw[i] == 0.0 && r[i] > tp {
                    pw[i] = POLISH_PENALTY;
                    changes += 1;
                }
            }
        }
        Some(changes)
    }

    /// The polished point written into the iterate and checked by the tier's own
    /// residuals and signs.
    fn certify(&mut self, q_lin: &[State]) -> bool {
        self.write_polished();
        let (r_dual, r_prim, gap_max, _) = self.residuals(q_lin);
        let signs_ok = (0..self.n).all(|s| {
            self.used_rows()
                .all(|i| self.t[s][i] >= -self.tol_primal() && self.lam[s][i] >= -self.tol_dual())
        });
        signs_ok
            && r_prim <= self.tol_primal()
            && r_dual <= self.tol_dual()
            && gap_max <= self.tol
            && self.input_stationarity() <= self.tol_stationarity()
    }

    /// Rows whose class the iterate does not decide yet (multiplier and slack within a
    /// factor [`POLISH_DECISIVE`] of each other, and one above [`POLISH_DEGENERATE`]).
    fn ambiguous_rows(&self) -> usize {
        (0..self.n)
            .map(|s| {
                self.used_rows()
                    .filter(|&i| {
                        let (l, t) = (self.lam[s][i], self.t[s][i]);
                        !(l.max(t) <= POLISH_DEGENERATE
                            || l >= POLISH_DECISIVE * t
                            || t >= POLISH_DECISIVE * l)
                    })
                    .count()
            })
            .sum()
    }

    /// The active rows (penalty `W`, multiplier estimate the iterate's `lambda`), the
    /// relaxed soft rows (their side) and the dropped rows, from the iterate.
    fn classify(&mut self) {
        for s in 0..self.n {
            let (t, lam) = (&self.t[s], &self.lam[s]);
            let (pw, py) = (&mut self.pw[s], &mut self.py[s]);
            *pw = [0.0; NI];
            *py = [0.0; NI];
            for i in 0..2 * NU {
                if lam[i] > t[i] {
                    pw[i] = POLISH_PENALTY;
                    py[i] = lam[i];
                }
            }
            for j in 0..self.nr {
                let i = row_at(j);
                self.rel[s][j] = 0.0;
                if self.soft[j] && t[i + 2] > lam[i + 2] {
                    // the slack is away from 0: the row is relaxed on the side it violates
                    let v = self.rows[j].dot(&self.x[s + 1]);
                    self.rel[s][j] = if v > 0.0 { 1.0 } else { -1.0 };
                    continue;
                }
                for side in [i, i + 1] {
                    if lam[side] > t[side] {
                        pw[side] = POLISH_PENALTY;
                        py[side] = lam[side];
                    }
                }
            }
        }
    }

    /// `u += a du`, `x += a dx`.
    fn move_point(&mut self, a: f64) {
        for s in 0..self.n {
            self.u[s] += a * self.du[s];
            self.x[s + 1] += a * self.dx[s + 1];
        }
    }

    /// The violation `a' z - h` of every active row into `cg_r` (0 elsewhere), the first
    /// conjugate direction `cg_p = cg_r`; returns (sum of squares, largest magnitude).
    fn violations(&mut self) -> (f64, f64) {
        let (mut rr, mut worst) = (0.0, 0.0_f64);
        for s in 0..self.n {
            let r = self.row_values(s);
            for i in self.used_rows() {
                let v = if self.pw[s][i] > 0.0 { r[i] } else { 0.0 };
                self.cg_r[s][i] = v;
                self.cg_p[s][i] = v;
                rr += v * v;
                worst = worst.max(v.abs());
            }
        }
        (rr, worst)
    }

    /// `a_i' z - h_i` of every rotor row and of both sides of every state row at stage
    /// `s` (the slacks left out).
    fn row_values(&self, s: usize) -> Rows {
        let mut r = [0.0; NI];
        let u = &self.u[s];
        for i in 0..NU {
            r[2 * i] = u[i] - self.du_hi;
            r[2 * i + 1] = self.du_lo - u[i];
        }
        for j in 0..self.nr {
            let i = row_at(j);
            let v = self.rows[j].dot(&self.x[s + 1]);
            r[i] = v - self.bound[j];
            r[i + 1] = -v - self.bound[j];
        }
        r
    }

    /// `C' p` (the conjugate direction through the active rows) as the gradients `gu`,
    /// `gx`.
    fn dual_gradient(&mut self) {
        for s in 0..self.n {
            let p = &self.cg_p[s];
            for i in 0..NU {
                self.gu[s][i] = p[2 * i] - p[2 * i + 1];
            }
            let mut gx = State::zeros();
            for j in 0..self.nr {
                let i = row_at(j);
                self.rows[j].axpy(p[i] - p[i + 1], &mut gx);
            }
            self.gx[s + 1] = gx;
        }
    }

    /// `M p = -C dz` (the step of [`Ipm::lq_pass`] on `C' p` is `dz = -H_W^-1 C' p`)
    /// into `cg_mp`; returns `p' M p`.
    fn dual_curvature(&mut self) -> f64 {
        let mut p_mp = 0.0;
        for s in 0..self.n {
            let du = &self.du[s];
            let dx = &self.dx[s + 1];
            for i in 0..NU {
                self.cg_mp[s][i * 2] = -du[i];
                self.cg_mp[s][i * 2 + 1] = du[i];
            }
            for j in 0..self.nr {
                let i = row_at(j);
                let c = self.rows[j].dot(dx);
                self.cg_mp[s][i] = -c;
                self.cg_mp[s][i + 1] = c;
            }
            for i in self.used_rows() {
                if self.pw[s][i] == 0.0 {
                    self.cg_mp[s][i] = 0.0;
                }
                p_mp += self.cg_p[s][i] * self.cg_mp[s][i];
            }
        }
        p_mp
    }

    /// `y += a p`, `r -= a M p`; returns (sum of squares of `r`, its largest magnitude).
    fn dual_step(&mut self, a: f64) -> (f64, f64) {
        let (mut rr, mut worst) = (0.0, 0.0_f64);
        for s in 0..self.n {
            for i in self.used_rows() {
                self.py[s][i] += a * self.cg_p[s][i];
                self.cg_r[s][i] -= a * self.cg_mp[s][i];
                let r = self.cg_r[s][i];
                rr += r * r;
                worst = worst.max(r.abs());
            }
        }
        (rr, worst)
    }

    /// The augmented Lagrangian's gradient at the current point into `gu`, `gx`.
    fn polish_gradient(&mut self, q_lin: &[State]) {
        for s in 0..self.n {
            let (pw, py, u) = (&self.pw[s], &self.py[s], &self.u[s]);
            for i in 0..NU {
                let up = py[2 * i] + pw[2 * i] * (u[i] - self.du_hi);
                let lo = py[2 * i + 1] + pw[2 * i + 1] * (self.du_lo - u[i]);
                self.gu[s][i] = self.r_diag[i] * u[i] + up - lo;
            }
            let k = s + 1;
            let x = &self.x[k];
            let mut gx = self.q_mul(k, x) + q_lin[k];
            for j in 0..self.nr {
                let i = row_at(j);
                let v = self.rows[j].dot(x);
                let b = self.bound[j];
                let plus = py[i] + pw[i] * (v - b);
                let minus = py[i + 1] + pw[i + 1] * (-v - b);
                let m = plus - minus + self.rel[s][j] * self.rho[j];
                self.rows[j].axpy(m, &mut gx);
            }
            self.gx[k] = gx;
        }
    }

    /// `y <- y + W (a' z - h)` on every active row.
    fn update_multipliers(&mut self) {
        for s in 0..self.n {
            let u = self.u[s];
            let x = self.x[s + 1];
            let (pw, py) = (&self.pw[s], &mut self.py[s]);
            for i in 0..NU {
                for (r, viol) in [(2 * i, u[i] - self.du_hi), (2 * i + 1, self.du_lo - u[i])] {
                    if pw[r] > 0.0 {
                        py[r] += pw[r] * viol;
                    }
                }
            }
            for j in 0..self.nr {
                let i = row_at(j);
                let v = self.rows[j].dot(&x);
                let b = self.bound[j];
                for (r, viol) in [(i, v - b), (i + 1, -v - b)] {
                    if pw[r] > 0.0 {
                        py[r] += pw[r] * viol;
                    }
                }
            }
        }
    }

    /// The polished point as an iterate: slacks from the rows, the polish's multipliers.
    fn write_polished(&mut self) {
        for s in 0..self.n {
            let u = self.u[s];
            let x = self.x[s + 1];
            let (t, lam, py) = (&mut self.t[s], &mut self.lam[s], &self.py[s]);
            for i in 0..NU {
                t[2 * i] = self.du_hi - u[i];
                t[2 * i + 1] = u[i] - self.du_lo;
                lam[2 * i] = py[2 * i];
                lam[2 * i + 1] = py[2 * i + 1];
            }
            for j in 0..self.nr {
                let i = row_at(j);
                let v = self.rows[j].dot(&x);
                let b = self.bound[j];
                let rel = self.rel[s][j];
                let sg = if rel != 0.0 { rel * v - b } else { 0.0 };
                if self.soft[j] {
                    self.sig[s][j] = sg;
                    t[i + 2] = sg;
                }
                t[i] = b + sg - v;
                t[i + 1] = b + sg + v;
                if rel > 0.0 {
                    (lam[i], lam[i + 1], lam[i + 2]) = (self.rho[j], 0.0, 0.0);
                } else if rel < 0.0 {
                    (lam[i], lam[i + 1], lam[i + 2]) = (0.0, self.rho[j], 0.0);
                } else {
                    lam[i] = py[i];
                    lam[i + 1] = py[i + 1];
                    if self.soft[j] {
                        lam[i + 2] = self.rho[j] - py[i] - py[i + 1];
                    }
                }
            }
        }
    }

    fn save_iterate(&mut self) {
        self.su.copy_from_slice(&self.u);
        self.sx.copy_from_slice(&self.x);
        self.ssig.copy_from_slice(&self.sig);
        self.st.copy_from_slice(&self.t);
        self.slam.copy_from_slice(&self.lam);
    }

    fn restore_iterate(&mut self) {
        self.u.copy_from_slice(&self.su);
        self.x.copy_from_slice(&self.sx);
        self.sig.copy_from_slice(&self.ssig);
        self.t.copy_from_slice(&self.st);
        self.lam.copy_from_slice(&self.slam);
    }
}
