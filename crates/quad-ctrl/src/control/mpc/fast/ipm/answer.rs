//! The interior-point tier's answer as the fast path's outcome, and the next step's
//! active-set guess from it.

use super::*;

impl FastMpc {
    /// The interior-point tier on the current step's data (the linear terms `q_base`, the
    /// drift, `x0`): on convergence its plan is the step's answer and its active rotor
    /// and vz rows (and relaxed soft vz bounds) are the next step's guess.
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
            Err(IpmFail::Iterations) => {
                self.prefer_ipm = false;
                return FastOutcome::Declined(DeclineReason::NoCertificate);
            }
            Err(IpmFail::Numerical) => {
                self.prefer_ipm = false;
                return FastOutcome::Declined(DeclineReason::Degenerate);
            }
        }
        let n = self.horizon;
        self.us.copy_from_slice(ipm.inputs());
        // hard state rows on the rolled-out plan (the soft ones are penalties)
        let tol = self.settings.tol_primal;
        let vz_rows = usize::from(self.vz.is_some());
        let hard_vz = matches!(self.vz, VzBound::Hard { .. });
        let hard_ok = self.other_rows.as_slice().iter().all(|r| {
            r.is_soft()
                || self.xs[1..]
                    .iter()
                    .all(|x| r.value(x).abs() <= r.bound + tol)
        }) && self.vz_params().is_none_or(|(vz_max, _)| {
            !hard_vz || self.xs[1..].iter().all(|x| x[VZ].abs() <= vz_max + tol)
        });
        if !hard_ok {
            self.prefer_ipm = false;
            return FastOutcome::Declined(DeclineReason::NoCertificate);
        }
        // the next step's guess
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
        let mut prefer = false;
        for k in 1..=n {
            for j in 0..ipm.state_rows() {
                let side = ipm.state_row_active(k, j);
                let relaxed = ipm.slack(k, j) > relaxed_floor;
                active += usize::from(side.is_some() || relaxed);
                if j < vz_rows {
                    if relaxed {
                        self.relaxed[k] = Side::of(self.xs[k][VZ] > 0.0);
                    } else if let Some(upper) = side {
                        if self.active.len() < self.settings.max_active {
                            self.active.push(Constraint::Vz { k, upper });
                        }
                    }
                } else if k >= 2 && (side.is_some() || relaxed) {
                    prefer = true;
                }
            }
        }
        self.prefer_ipm = prefer;
        self.last_lambda_min = 0.0;
        FastOutcome::InteriorPoint {
            iterations: ipm.iterations(),
            active,
        }
    }
}
