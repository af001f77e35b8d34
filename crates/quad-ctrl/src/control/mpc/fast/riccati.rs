//! The cached Riccati operator: the affine pass of the stationary recursion (`P`, `K` of
//! the DARE, cached at setup) from the linear cost terms, the sensitivity passes and the
//! Schur table `C H^-1 C'` they give (module documentation of [`super`]).

use super::*;

impl FastMpc {
    /// Affine Riccati pass with the linear terms in `q_lin`, `s_lin` from `x0` into
    /// `xs`, `us` (or into the sensitivity buffers when `sens`).
    pub(super) fn pass(&mut self, x0: &State, sens: bool, first_nonzero: usize) {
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
    pub(super) fn build_base_terms(&mut self) {
        let n = self.horizon;
        self.q_base[0] = State::zeros();
        for k in 1..n {
            self.q_base[k] = -self.q_diag.component_mul(&self.refs[k - 1]);
        }
        self.q_base[n] = -(self.p_term * self.refs[n - 1]);
    }

    /// `q_lin = q_base + relaxed penalties` (`+-rho c` per relaxed soft row), `s_lin = 0`.
    pub(super) fn reset_terms(&mut self) {
        let nr = self.nr();
        if !self.relaxed.iter().any(|side| side.is_some()) {
            // no penalty term: the common case, without the per-row pass
            self.q_lin.copy_from_slice(&self.q_base);
            self.s_lin.iter_mut().for_each(|s| *s = Input::zeros());
            return;
        }
        for k in 0..=self.horizon {
            self.q_lin[k] = self.q_base[k];
            for (row, r) in self.rows.as_slice().iter().enumerate() {
                let side = self.relaxed[k * nr + row];
                if let (true, Some(rho)) = (side.is_some(), r.rho) {
                    self.sparse[row].axpy(rho * side.sign(), &mut self.q_lin[k]);
                }
            }
        }
        self.s_lin.iter_mut().for_each(|s| *s = Input::zeros());
    }

    /// Sensitivity pass: the plan for a unit linear cost on the variable of `c` (in its
    /// "<=" orientation), from `x0 = 0` without references, into the sensitivity buffers.
    pub(super) fn sensitivity(&mut self, c: &Constraint) {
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
    /// every step. Cost at setup: `(4 + r) N` sensitivity passes.
    pub(super) fn build_schur_table(&mut self) {
        let n = self.horizon;
        let nr = self.nr();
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
                Constraint::Row {
                    k: (bj - NU * n) / nr + 1,
                    row: (bj - NU * n) % nr,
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
                for (row, r) in self.rows.as_slice().iter().enumerate() {
                    self.schur_table[(NU * n + (k - 1) * nr + row) * nb + bj] =
                        -r.value(&self.sens_x[k]);
                }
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
}
