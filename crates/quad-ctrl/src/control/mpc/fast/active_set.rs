//! The primal-dual active-set iteration (Hintermueller, Ito & Kunisch 2002): the guess
//! (the previous set shifted by a stage), the rows as "<=" constraints, the KKT check
//! (violations, multiplier signs, relaxed soft bounds) and the corrections.

use super::*;

impl FastMpc {
    /// Replace the warm-start guess (for example with the QP solver's active set after the
    /// fast path declined). Soft vz bounds with positive slack go in `relaxed_steps`.
    /// Entries beyond capacity or out of range are ignored.
    pub fn set_active_set(
        &mut self,
        active: impl IntoIterator<Item = Constraint>,
        relaxed_steps: impl IntoIterator<Item = (usize, bool)>,
    ) {
        self.active.clear();
        for c in active {
            if self.active.len() < self.settings.max_active && self.valid(&c) {
                self.active.push(c);
            }
        }
        self.relaxed.iter_mut().for_each(|r| *r = Side::None);
        for (k, upper) in relaxed_steps {
            if (1..=self.horizon).contains(&k) {
                self.relaxed[k] = Side::of(upper);
            }
        }
    }

    pub(super) fn valid(&self, c: &Constraint) -> bool {
        match *c {
            Constraint::Rotor { k, i, .. } => k < self.horizon && i < NU,
            Constraint::Vz { k, .. } => {
                (1..=self.horizon).contains(&k) && !matches!(self.vz, VzBound::None)
            }
        }
    }

    /// Shift the stored active set and relaxed flags one stage earlier (called at the start
    /// of each solve: the previous step's plan, shifted, is the guess).
    pub(super) fn shift_guess(&mut self) {
        self.next_active.clear();
        for c in self.active.iter() {
            match *c {
                Constraint::Rotor { k, i, upper } if k >= 1 => self
                    .next_active
                    .push(Constraint::Rotor { k: k - 1, i, upper }),
                Constraint::Vz { k, upper } if k >= 2 => {
                    self.next_active.push(Constraint::Vz { k: k - 1, upper })
                }
                _ => {}
            }
        }
        core::mem::swap(&mut self.active, &mut self.next_active);
        for k in 1..self.horizon {
            self.relaxed[k] = self.relaxed[k + 1];
        }
        self.relaxed[self.horizon] = Side::None;
        self.relaxed[0] = Side::None;
    }

    /// Value of the constrained quantity of `c` in a trajectory, in "<=" orientation:
    /// returns `(value, bound)` such that the constraint reads `value <= bound`.
    #[inline]
    pub(super) fn row_value(&self, c: &Constraint, sens: bool) -> (f64, f64) {
        let (xs, us) = if sens {
            (&self.sens_x, &self.sens_u)
        } else {
            (&self.xs, &self.us)
        };
        match *c {
            Constraint::Rotor { k, i, upper } => {
                if upper {
                    (us[k][i], self.du_hi)
                } else {
                    (-us[k][i], -self.du_lo)
                }
            }
            Constraint::Vz { k, upper } => {
                let vz_max = self.vz_params().map(|v| v.0).unwrap_or(f64::INFINITY);
                if upper {
                    (xs[k][VZ], vz_max)
                } else {
                    (-xs[k][VZ], vz_max)
                }
            }
        }
    }

    /// Put a unit linear cost in "<=" orientation on the variable of `c`, scaled by `w`,
    /// into `q_lin` / `s_lin`; returns the stage where it sits.
    #[inline]
    pub(super) fn add_row_term(&mut self, c: &Constraint, w: f64) -> usize {
        match *c {
            Constraint::Rotor { k, i, upper } => {
                self.s_lin[k][i] += if upper { w } else { -w };
                k
            }
            Constraint::Vz { k, upper } => {
                self.q_lin[k][VZ] += if upper { w } else { -w };
                k
            }
        }
    }

    /// Number of distinct constraint rows up to orientation: `4 N` rotor rows and `N` vz rows.
    #[inline]
    pub(super) fn n_base(&self) -> usize {
        5 * self.horizon
    }

    /// Index of the row of `c` among the base rows (upper orientation) and its sign.
    #[inline]
    pub(super) fn base_row(&self, c: &Constraint) -> (usize, f64) {
        match *c {
            Constraint::Rotor { k, i, upper } => (NU * k + i, if upper { 1.0 } else { -1.0 }),
            Constraint::Vz { k, upper } => {
                (NU * self.horizon + k - 1, if upper { 1.0 } else { -1.0 })
            }
        }
    }

    #[inline]
    pub(super) fn push_candidate(&mut self, c: Constraint) {
        if self.next_active.len() < self.next_active.capacity() {
            self.next_active.push(c);
        } else {
            self.overflow = true;
        }
    }

    /// Most violated inactive constraints of the current plan, appended to `next_active`
    /// (all violated ones, in stage order). Returns the largest violation.
    pub(super) fn collect_violations(&mut self) -> f64 {
        self.next_active.clear();
        self.overflow = false;
        self.relaxed_in_scan = false;
        let tol = self.settings.tol_primal;
        let mut worst: f64 = 0.0;
        let n = self.horizon;
        for k in 0..n {
            for i in 0..NU {
                let u = self.us[k][i];
                let up = Constraint::Rotor { k, i, upper: true };
                let lo = Constraint::Rotor { k, i, upper: false };
                if u > self.du_hi + tol && !self.active.contains(&up) {
                    worst = worst.max(u - self.du_hi);
                    self.push_candidate(up);
                } else if u < self.du_lo - tol && !self.active.contains(&lo) {
                    worst = worst.max(self.du_lo - u);
                    self.push_candidate(lo);
                }
            }
        }
        if let Some((vz_max, _)) = self.vz_params() {
            for k in 1..=n {
                let vz = self.xs[k][VZ];
                let up = Constraint::Vz { k, upper: true };
                let lo = Constraint::Vz { k, upper: false };
                if !self.relaxed[k].is_some() {
                    let (violated, c, side) = if vz > vz_max + tol && !self.active.contains(&up) {
                        (vz - vz_max, up, Side::Upper)
                    } else if vz < -vz_max - tol && !self.active.contains(&lo) {
                        (-vz_max - vz, lo, Side::Lower)
                    } else {
                        (0.0, up, Side::None)
                    };
                    if side.is_some() {
                        worst = worst.max(violated);
                        if self.dependent[k] == side {
                            // vz_k is fixed by active rotor bounds and violates its bound. If
                            // rotors of the last stage before it push the same way, they are
                            // the wrong guess: free them and make the vz bound active.
                            // Otherwise no input can meet the bound: with the soft bound its
                            // penalty is active (relax it); a hard bound stays violated and
                            // the path declines.
                            let pushes = side == Side::Upper;
                            let before = self.active.len();
                            self.active.retain(|a| {
                                !matches!(*a, Constraint::Rotor { k: ka, upper, .. }
                                    if ka + 1 == k && upper == pushes)
                            });
                            if self.active.len() < before {
                                self.relaxed_in_scan = true;
                                self.dependent[k] = Side::None;
                                self.push_candidate(c);
                            } else if matches!(self.vz, VzBound::Soft { .. }) {
                                self.relaxed[k] = side;
                                self.relaxed_in_scan = true;
                            } else {
                                self.push_candidate(c);
                            }
                        } else {
                            self.push_candidate(c);
                        }
                    }
                }
            }
        }
        worst
    }

    /// Primal-dual active-set iterations (Hintermueller, Ito & Kunisch 2002) from the
    /// guess in `active` / `relaxed`: every correction updates the whole set at once, then
    /// the KKT check is repeated.
    pub(super) fn pdas(
        &mut self,
        x0: &State,
        admm_iterations: usize,
        max_corrections: usize,
        budget: &mut StepBudget,
    ) -> FastOutcome {
        self.dependent.iter_mut().for_each(|d| *d = Side::None);
        let rho = match self.vz {
            VzBound::Soft { rho, .. } => Some(rho),
            _ => None,
        };
        for corr in 0..=max_corrections {
            if let Err(e) = budget.charge(1) {
                return FastOutcome::Declined(e.into());
            }
            if let Err(reason) = self.solve_eqp(x0, budget) {
                return FastOutcome::Declined(reason);
            }
            let m = self.active.len();
            let lmax = self.lambda[..m].iter().fold(1.0f64, |a, l| a.max(l.abs()));
            let tol_d = self.settings.tol_dual * lmax;
            let mut changed = false;
            // (a) negative multipliers leave; (b) soft bounds above rho are relaxed
            let mut j = 0;
            let mut kept = 0;
            while j < m {
                let c = self.active[j];
                let l = self.lambda[j];
                let over_rho = match (c, rho) {
                    (Constraint::Vz { .. }, Some(rho)) => l - rho > tol_d,
                    _ => false,
                };
                if l < -tol_d {
                    changed = true;
                } else if over_rho {
                    if let Constraint::Vz { k, upper } = c {
                        self.relaxed[k] = Side::of(upper);
                    }
                    changed = true;
                } else {
                    self.active[kept] = c;
                    self.lambda[kept] = l;
                    kept += 1;
                }
                j += 1;
            }
            self.active.truncate(kept);
            // (d) violated inactive constraints (judged on the current plan)
            let violation = self.collect_violations();
            changed |= self.relaxed_in_scan;
            // (c) relaxed bounds that the plan no longer violates go back to the active set
            if let Some((vz_max, _)) = self.vz_params() {
                for k in 1..=self.horizon {
                    let r = self.relaxed[k];
                    if r.is_some() && self.xs[k][VZ] * r.sign() < vz_max - self.settings.tol_primal
                    {
                        self.relaxed[k] = Side::None;
                        self.push_candidate(Constraint::Vz {
                            k,
                            upper: r == Side::Upper,
                        });
                        changed = true;
                    }
                }
            }
            if !changed && violation <= self.settings.tol_primal {
                if self.other_rows_violated() {
                    return FastOutcome::Declined(DeclineReason::UnsupportedRow);
                }
                self.last_lambda_min = self.lambda[..m].iter().copied().fold(0.0, f64::min);
                return FastOutcome::ActiveSet {
                    corrections: corr,
                    active: m,
                    admm_iterations,
                };
            }
            if corr == max_corrections {
                break;
            }
            if self.overflow || kept + self.next_active.len() > self.settings.max_active {
                return FastOutcome::Declined(DeclineReason::TooManyActive);
            }
            for idx in 0..self.next_active.len() {
                let c = self.next_active[idx];
                self.active.push(c);
            }
        }
        FastOutcome::Declined(DeclineReason::NoCertificate)
    }

    /// Whether the current plan violates a state bound other than vz (tilt) by more than
    /// the primal tolerance: such a plan cannot be certified here.
    pub(super) fn other_rows_violated(&self) -> bool {
        let tol = self.settings.tol_primal;
        self.other_rows.as_slice().iter().any(|r: &StateRow| {
            self.xs[1..]
                .iter()
                .any(|x| r.value(x).abs() > r.bound + tol)
        })
    }

    /// Largest violation of the hard constraints (rotor bounds, and vz bounds unless
    /// relaxed) by the current plan (0 when feasible).
    pub fn max_violation(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for u in self.us.iter() {
            for v in u.iter() {
                worst = worst.max(v - self.du_hi).max(self.du_lo - v);
            }
        }
        if let Some((vz_max, _)) = self.vz_params() {
            for k in 1..=self.horizon {
                if !self.relaxed[k].is_some() {
                    worst = worst.max(self.xs[k][VZ].abs() - vz_max);
                }
            }
        }
        worst
    }
}
