//! The primal-dual active-set iteration (Hintermueller, Ito & Kunisch 2002): the guess
//! (the previous set shifted by a stage), the rows as "<=" constraints, the KKT check
//! (violations, multiplier signs, relaxed soft bounds) and the corrections.

use super::*;

impl FastMpc {
    /// Replace the warm-start guess (for example with the QP solver's active set after the
    /// fast path declined, or an empty one at a reset). Soft state rows with positive
    /// slack go in `relaxed_rows` as `(k, row, upper)`. Entries beyond capacity, out of
    /// range, or relaxing a hard row are ignored. An ADMM iterate carried from a step
    /// stopped by its budget is forgotten too (the guess set here replaces the path's own).
    pub fn set_active_set(
        &mut self,
        active: impl IntoIterator<Item = Constraint>,
        relaxed_rows: impl IntoIterator<Item = (usize, usize, bool)>,
    ) {
        if let Some(admm) = self.admm.as_mut() {
            admm.drop_carried();
        }
        self.active.clear();
        for c in active {
            if self.active.len() < self.settings.max_active && self.valid(&c) {
                self.active.push(c);
            }
        }
        self.relaxed.iter_mut().for_each(|r| *r = Side::None);
        let nr = self.nr();
        for (k, row, upper) in relaxed_rows {
            if (1..=self.horizon).contains(&k) && row < nr && self.rows.as_slice()[row].is_soft() {
                self.relaxed[k * nr + row] = Side::of(upper);
            }
        }
    }

    pub(super) fn valid(&self, c: &Constraint) -> bool {
        match *c {
            Constraint::Rotor { k, i, .. } => k < self.horizon && i < NU,
            Constraint::Row { k, row, .. } => (1..=self.horizon).contains(&k) && row < self.nr(),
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
                Constraint::Row { k, row, upper } if k >= 2 => {
                    self.next_active.push(Constraint::Row {
                        k: k - 1,
                        row,
                        upper,
                    })
                }
                _ => {}
            }
        }
        // The new last stage repeats the rows the previous plan held at its last stage
        // (its rotor bounds at stage N - 1, its state rows at step N), as a shifted
        // input sequence repeats its last move: on the recorded hard states the guess
        // without them left the tail's rotor bounds violated by up to 30 N at the first
        // correction (docs/fastpath.md, "Every row predicted").
        let n = self.horizon;
        for idx in 0..self.next_active.len() {
            let tail = match self.next_active[idx] {
                Constraint::Rotor { k, i, upper } if k + 2 == n => {
                    Constraint::Rotor { k: k + 1, i, upper }
                }
                Constraint::Row { k, row, upper } if k + 1 == n => Constraint::Row {
                    k: k + 1,
                    row,
                    upper,
                },
                _ => continue,
            };
            if self.next_active.len() < self.next_active.capacity() {
                self.next_active.push(tail);
            }
        }
        core::mem::swap(&mut self.active, &mut self.next_active);
        let nr = self.nr();
        self.relaxed.copy_within(2 * nr..(n + 1) * nr, nr);
        self.relaxed[..nr].fill(Side::None);
        self.relaxed[n * nr..].fill(Side::None);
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
            Constraint::Row { k, row, upper } => {
                let v = self.sparse[row].dot(&xs[k]);
                (if upper { v } else { -v }, self.rows.as_slice()[row].bound)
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
            Constraint::Row { k, row, upper } => {
                let c = self.sparse[row];
                c.axpy(if upper { w } else { -w }, &mut self.q_lin[k]);
                k
            }
        }
    }

    /// Number of distinct constraint rows up to orientation: `4 N` rotor rows and `r N`
    /// state rows.
    #[inline]
    pub(super) fn n_base(&self) -> usize {
        (NU + self.nr()) * self.horizon
    }

    /// Index of the row of `c` among the base rows (upper orientation) and its sign.
    #[inline]
    pub(super) fn base_row(&self, c: &Constraint) -> (usize, f64) {
        match *c {
            Constraint::Rotor { k, i, upper } => (NU * k + i, if upper { 1.0 } else { -1.0 }),
            Constraint::Row { k, row, upper } => (
                NU * self.horizon + (k - 1) * self.nr() + row,
                if upper { 1.0 } else { -1.0 },
            ),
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
        let nr = self.nr();
        for k in 1..=n {
            for row in 0..nr {
                let idx = k * nr + row;
                if self.relaxed[idx].is_some() {
                    continue;
                }
                let r = self.rows.as_slice()[row];
                let v = self.sparse[row].dot(&self.xs[k]);
                let up = Constraint::Row {
                    k,
                    row,
                    upper: true,
                };
                let lo = Constraint::Row {
                    k,
                    row,
                    upper: false,
                };
                let (violated, c, side) = if v > r.bound + tol && !self.active.contains(&up) {
                    (v - r.bound, up, Side::Upper)
                } else if v < -r.bound - tol && !self.active.contains(&lo) {
                    (-r.bound - v, lo, Side::Lower)
                } else {
                    continue;
                };
                worst = worst.max(violated);
                if self.dependent[idx] != side {
                    self.push_candidate(c);
                    continue;
                }
                // The row at step k is fixed by active rotor bounds of stage k - 1 and
                // violates its bound. If some of those rotors push it the same way, they
                // are the wrong guess: free them and make the row active. Otherwise no
                // input can meet the bound: a soft row's penalty is active (relax it); a
                // hard one stays violated and the path declines.
                let gain = self.row_gain[row];
                let before = self.active.len();
                self.active.retain(|a| {
                    !matches!(*a, Constraint::Rotor { k: ka, i, upper }
                        if ka + 1 == k
                            && gain[i] != 0.0
                            && ((gain[i] > 0.0) == upper) == (side == Side::Upper))
                });
                if self.active.len() < before {
                    self.relaxed_in_scan = true;
                    self.dependent[idx] = Side::None;
                    self.push_candidate(c);
                } else if r.is_soft() {
                    self.relaxed[idx] = side;
                    self.relaxed_in_scan = true;
                } else {
                    self.push_candidate(c);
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
        let nr = self.nr();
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
                let over_rho = match c {
                    Constraint::Row { row, .. } => self.rows.as_slice()[row]
                        .rho
                        .is_some_and(|rho| l - rho > tol_d),
                    Constraint::Rotor { .. } => false,
                };
                if l < -tol_d {
                    changed = true;
                } else if over_rho {
                    if let Constraint::Row { k, row, upper } = c {
                        self.relaxed[k * nr + row] = Side::of(upper);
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
            for k in 1..=self.horizon {
                for row in 0..nr {
                    let side = self.relaxed[k * nr + row];
                    let r = &self.rows.as_slice()[row];
                    if side.is_some()
                        && self.sparse[row].dot(&self.xs[k]) * side.sign()
                            < r.bound - self.settings.tol_primal
                    {
                        self.relaxed[k * nr + row] = Side::None;
                        self.push_candidate(Constraint::Row {
                            k,
                            row,
                            upper: side == Side::Upper,
                        });
                        changed = true;
                    }
                }
            }
            if !changed && violation <= self.settings.tol_primal {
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

    /// Largest violation of the constraints held as hard here (rotor bounds, and state
    /// rows unless relaxed) by the current plan (0 when feasible).
    pub fn max_violation(&self) -> f64 {
        // (`if e > worst`: a NaN is passed over as by `f64::max`, in one instruction; the
        // rows zipped, not indexed: this runs on every step, and at N = 50 the indexed
        // form with `f64::max` was 18 k instructions, docs/fastpath.md "S1 medians after
        // issue 11")
        let mut worst: f64 = 0.0;
        let mut raise = |e: f64| {
            if e > worst {
                worst = e;
            }
        };
        for u in self.us.iter() {
            for &v in u.iter() {
                raise(v - self.du_hi);
                raise(self.du_lo - v);
            }
        }
        let nr = self.nr();
        if nr > 0 {
            let rows = &self.rows.as_slice()[..nr];
            let sparse = &self.sparse[..nr];
            let stages = self.xs[1..=self.horizon].iter();
            let relaxed = self.relaxed[nr..(self.horizon + 1) * nr].chunks_exact(nr);
            for (x, relaxed) in stages.zip(relaxed) {
                for ((c, r), side) in sparse.iter().zip(rows).zip(relaxed) {
                    if !side.is_some() {
                        raise(c.dot(x).abs() - r.bound);
                    }
                }
            }
        }
        worst
    }
}
