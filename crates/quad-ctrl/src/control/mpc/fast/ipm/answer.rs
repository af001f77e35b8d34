//! The interior-point tier's answer as the fast path's outcome, and the next step's
//! active-set guess from it.

use super::*;

impl FastMpc {
    /// The interior-point tier on the current step's data (the linear terms `q_base`, the
    /// drift, `x0`): on convergence its plan is the step's answer and its active rows
    /// (and relaxed soft rows) are the next step's guess.
    pub(in super::super) fn interior_point(
        &mut self,
        x0: &State,
        budget: &mut StepBudget,
    ) -> FastOutcome {
        let Some(ipm) = self.ipm.as_mut() else {
            return FastOutcome::Declined(DeclineReason::NoCertificate);
        };
        match ipm.solve(x0, &self.q_base, &self.drift, &mut self.xs, budget) {
            Ok(_) => {}
            Err(IpmFail::Budget(e)) => return FastOutcome::Declined(e.into()),
            Err(IpmFail::Iterations) => return FastOutcome::Declined(DeclineReason::NoCertificate),
            Err(IpmFail::Numerical) => return FastOutcome::Declined(DeclineReason::Degenerate),
        }
        let n = self.horizon;
        self.us.copy_from_slice(ipm.inputs());
        // hard state rows on the rolled-out plan (the soft ones are penalties)
        let tol = self.settings.tol_primal;
        let hard_ok = self.rows.as_slice().iter().all(|r| {
            r.is_soft()
                || self.xs[1..]
                    .iter()
                    .all(|x| r.value(x).abs() <= r.bound + tol)
        });
        if !hard_ok {
            return FastOutcome::Declined(DeclineReason::NoCertificate);
        }
        // the next step's guess: every active row, every relaxed soft row
        let ipm = self.ipm.as_ref().expect("checked above");
        self.active.clear();
        self.relaxed.iter_mut().for_each(|r| *r = Side::None);
        let mut active = 0;
        for s in 0..n {
            for i in 0..NU {
                if let Some(upper) = ipm.rotor_active(s, i) {
                    active += 1;
                    if self.active.len() < self.settings.max_active {
                        self.active.push(Constraint::Rotor { k: s, i, upper });
                    }
                }
            }
        }
        let relaxed_floor = 1e-7;
        let nr = self.rows.len();
        for k in 1..=n {
            for j in 0..ipm.state_rows() {
                let side = ipm.state_row_active(k, j);
                let relaxed = ipm.slack(k, j) > relaxed_floor;
                active += usize::from(side.is_some() || relaxed);
                if relaxed {
                    let v = self.rows.as_slice()[j].value(&self.xs[k]);
                    self.relaxed[k * nr + j] = Side::of(v > 0.0);
                } else if let Some(upper) = side {
                    if self.active.len() < self.settings.max_active {
                        self.active.push(Constraint::Row { k, row: j, upper });
                    }
                }
            }
        }
        self.last_lambda_min = 0.0;
        FastOutcome::InteriorPoint {
            iterations: ipm.iterations(),
            active,
            polished: ipm.polishes().1 > 0,
        }
    }
}
