//! The interior-point iterate: its starting point, the step length to the boundary and
//! the step (module documentation of [`super`]).

// Stage- and row-indexed numerics: the indices are the math's (s, i, j).
#![allow(clippy::needless_range_loop)]

use super::*;

impl Ipm {
    /// The starting point: hover inputs (strictly inside the box), the states they give,
    /// slacks and row slacks at least 1 from their bounds, multipliers 1.
    pub(super) fn init(&mut self, x0: &State, drift: &State) {
        self.x[0] = *x0;
        let margin = 0.05 * (self.du_hi - self.du_lo);
        // every row starts at about the same complementarity: the soft rows' multipliers
        // must add up to their penalty, the others are scaled to match
        let mu0 = self.rho[..self.nr]
            .iter()
            .fold(1.0_f64, |m, &r| m.max(r / 3.0));
        for s in 0..self.n {
            self.u[s] = self.u_start[s].map(|v| {
                if v.is_finite() {
                    v.clamp(self.du_lo + margin, self.du_hi - margin)
                } else {
                    0.0
                }
            });
            self.x[s + 1] = self.a_mul(&self.x[s]) + self.b * self.u[s] + drift;
            self.nu[s] = State::zeros();
            self.t[s] = [1.0; NI];
            self.lam[s] = [0.0; NI];
            for i in 0..NU {
                self.t[s][2 * i] = self.du_hi - self.u[s][i];
                self.t[s][2 * i + 1] = self.u[s][i] - self.du_lo;
                self.lam[s][2 * i] = mu0 / self.t[s][2 * i];
                self.lam[s][2 * i + 1] = mu0 / self.t[s][2 * i + 1];
            }
            for j in 0..self.nr {
                let v = self.rows[j].dot(&self.x[s + 1]);
                let b = self.bound[j];
                let i = row_at(j);
                let sg = if self.soft[j] {
                    (v.abs() - b).max(0.0) + 1.0
                } else {
                    0.0
                };
                self.sig[s][j] = sg;
                self.t[s][i] = (b + sg - v).max(1.0);
                self.t[s][i + 1] = (b + sg + v).max(1.0);
                if self.soft[j] {
                    // dual feasible in the slack: the three multipliers add up to rho
                    let l = self.rho[j] / 3.0;
                    self.lam[s][i] = l;
                    self.lam[s][i + 1] = l;
                    self.t[s][i + 2] = sg;
                    self.lam[s][i + 2] = l;
                } else {
                    self.lam[s][i] = mu0 / self.t[s][i];
                    self.lam[s][i + 1] = mu0 / self.t[s][i + 1];
                }
            }
        }
    }

    /// Largest step in `(0, 1]` keeping every slack and multiplier nonnegative.
    pub(super) fn step_length(&self) -> f64 {
        let mut a: f64 = 1.0;
        for s in 0..self.n {
            for i in self.used_rows() {
                let (dt, dl) = (self.dt[s][i], self.dlam[s][i]);
                if dt < 0.0 {
                    a = a.min(-self.t[s][i] / dt);
                }
                if dl < 0.0 {
                    a = a.min(-self.lam[s][i] / dl);
                }
            }
        }
        a
    }

    pub(super) fn take_step(&mut self, alpha: f64) {
        for s in 0..self.n {
            self.u[s] += alpha * self.du[s];
            self.x[s + 1] += alpha * self.dx[s + 1];
            for j in 0..self.nr {
                self.sig[s][j] += alpha * self.dsig[s][j];
            }
            for i in 0..NI {
                self.t[s][i] += alpha * self.dt[s][i];
                self.lam[s][i] += alpha * self.dlam[s][i];
            }
        }
    }
}
