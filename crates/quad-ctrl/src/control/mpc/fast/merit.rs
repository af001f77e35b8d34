//! The QP's own objective of a plan that is not certified, for the step that runs out of
//! time or work: which of the plans it has (the previous plan shifted, the step's latest
//! iterate) is the better answer from the current state (docs/fastpath.md, "Deadline").
//!
//! A candidate is an input sequence: its first `prefix` moves given, projected onto the
//! rotor box, then the unconstrained plan's affine policy `du_k = d_k - K x_k` of this step
//! (the Riccati feed-forward of the references and the LQR gain), projected too, out to
//! `N`. It is rolled out from the step's `x0` through the prediction model (drift
//! included) and scored by the QP's objective: the quadratic cost plus each soft state
//! row's exact penalty `rho max(0, |c' x_k| - b)`; a hard row's violation is kept apart and
//! compared first.

use super::*;

/// Tolerance on the hard rows' summed violation below which two candidates count as
/// equally feasible (their units: m/s, rad, rad/s).
const HARD_TIE: f64 = 1e-9;

/// The QP's objective of a candidate plan rolled out from the step's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Merit {
    /// Summed violation of the hard state rows over the predicted steps (0 when none is
    /// violated; with soft rows always 0).
    pub hard_violation: f64,
    /// Summed excess of the soft state rows over their bounds (their exact penalties'
    /// argument; 0 when the plan keeps every row).
    pub soft_violation: f64,
    /// The QP's objective: quadratic cost (reference preview, terminal weight `P`) plus
    /// the soft rows' exact penalties.
    pub cost: f64,
}

impl Merit {
    /// Whether this candidate is the better answer: less hard-row violation (beyond
    /// 1e-9 summed), else a lower objective. Non-finite merits never win.
    pub fn better_than(&self, other: &Self) -> bool {
        if !(self.hard_violation.is_finite() && self.cost.is_finite()) {
            return false;
        }
        if !(other.hard_violation.is_finite() && other.cost.is_finite()) {
            return true;
        }
        if self.hard_violation < other.hard_violation - HARD_TIE {
            return true;
        }
        if self.hard_violation > other.hard_violation + HARD_TIE {
            return false;
        }
        self.cost < other.cost
    }
}

impl FastMpc {
    /// Whether this step's solve made a plan from its state (the unconstrained pass ran:
    /// every solve whose data were finite), so that [`FastMpc::load_iterate`] and
    /// [`FastMpc::rollout_candidate`] refer to this step.
    pub fn has_iterate(&self) -> bool {
        self.iterate_ready
    }

    /// The candidate's moves `du_0..du_{N-1}` (N): fill the first `prefix` of them before
    /// [`FastMpc::rollout_candidate`]; after it, the rolled-out moves.
    pub fn candidate_mut(&mut self) -> &mut [Input] {
        &mut self.cand_u
    }

    /// The rolled-out candidate's moves (N, projected onto the rotor box).
    pub fn candidate_inputs(&self) -> &[Input] {
        &self.cand_u
    }

    /// The rolled-out candidate's states `x_0..x_N`.
    pub fn candidate_states(&self) -> &[State] {
        &self.cand_x
    }

    /// Put the step's latest complete iterate (the unconstrained plan, or the last
    /// active-set solve that finished) into the candidate's moves.
    pub fn load_iterate(&mut self) {
        self.cand_u.copy_from_slice(&self.iter_u);
    }

    /// Roll the candidate out from `x0` (the step's QP state): the first `prefix` moves of
    /// [`FastMpc::candidate_mut`], then the unconstrained policy, each projected onto the
    /// rotor box; the QP's objective of the result. Allocation-free, `O(N)`.
    pub fn rollout_candidate(&mut self, x0: &State, prefix: usize) -> Merit {
        let n = self.horizon;
        let prefix = prefix.min(n);
        let nr = self.nr();
        let mut cost = 0.0;
        let mut hard = 0.0;
        let mut soft = 0.0;
        self.cand_x[0] = *x0;
        for k in 0..n {
            let x = self.cand_x[k];
            let mut du = if k < prefix {
                self.cand_u[k]
            } else {
                self.free_ff[k] - self.k * x
            };
            for v in du.iter_mut() {
                // NaN stays NaN here and makes the merit non-finite (it never wins)
                *v = v.clamp(self.du_lo, self.du_hi);
            }
            self.cand_u[k] = du;
            cost += 0.5 * du.component_mul(&self.r_diag).dot(&du);
            let next = self.a * x + self.b * du + self.drift;
            self.cand_x[k + 1] = next;
            let e = next - self.refs[k];
            cost += if k + 1 < n {
                0.5 * e.component_mul(&self.q_diag).dot(&e)
            } else {
                0.5 * e.dot(&(self.p_term * e))
            };
            for row in 0..nr {
                let r = self.rows.as_slice()[row];
                let excess = self.sparse[row].dot(&next).abs() - r.bound;
                if excess > 0.0 {
                    match r.rho {
                        Some(rho) => {
                            cost += rho * excess;
                            soft += excess;
                        }
                        None => hard += excess,
                    }
                }
            }
        }
        Merit {
            hard_violation: hard,
            soft_violation: soft,
            cost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hard_feasibility_comes_first_then_cost() {
        let m = |h, c| Merit {
            hard_violation: h,
            soft_violation: 0.0,
            cost: c,
        };
        assert!(m(0.0, 10.0).better_than(&m(1e-3, 1.0)));
        assert!(!m(1e-3, 1.0).better_than(&m(0.0, 10.0)));
        assert!(m(0.0, 1.0).better_than(&m(1e-12, 2.0)));
        assert!(!m(0.0, 2.0).better_than(&m(0.0, 2.0)));
        assert!(!m(0.0, f64::NAN).better_than(&m(5.0, 5.0)));
        assert!(m(5.0, 5.0).better_than(&m(0.0, f64::INFINITY)));
    }
}
