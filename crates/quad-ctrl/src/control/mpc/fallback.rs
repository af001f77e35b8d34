//! What a step of the MPC answers when no plan is certified in time or the solver
//! fails: the shifted previous plan, else the LQR move (module documentation of
//! [`super`], docs/fastpath.md "Deadline"); and the deadline's bookkeeping (changing
//! it between steps, timing Clarabel so that a solve that cannot finish is not started).

use super::*;

impl Mpc {
    /// With a deadline and no Clarabel timing yet, one Clarabel solve of the QP as
    /// built (the reference at the origin), so that the first step that needs Clarabel
    /// knows whether it can finish in the time left (see [`Mpc::clarabel_fastest_solve`]);
    /// without it the first such step would start a solve that overruns the deadline by
    /// its start (measured: 4 ms at N = 200). Nothing else of the MPC changes (Clarabel
    /// keeps no iterate between solves).
    pub(super) fn calibrate_clarabel(&mut self) {
        if self.settings.deadline.is_finite() && self.qp.shortest_possible_solve() == 0.0 {
            let _ = self.qp.solve_within(f64::INFINITY, u32::MAX);
        }
    }

    /// The deadline passed or the work budget ran out before a plan was certified: the
    /// better of the shifted previous plan and this step's latest iterate (by the QP's
    /// objective from this step's state, [`Mpc::out_of_budget_move`]), else the saturated
    /// LQR move, with status [`MpcStatus::Deadline`] or [`MpcStatus::WorkBudget`].
    /// `x0`, `frame`: this step's QP state and frame.
    pub(super) fn out_of_budget(
        &mut self,
        t: f64,
        x: &State,
        (x0, frame): (&State, QpFrame),
        start: Instant,
        why: Exhausted,
    ) -> Input {
        let u = self.out_of_budget_move(t, x, x0, frame);
        match why {
            Exhausted::Deadline => {
                self.counts.deadline += 1;
                self.last_status = MpcStatus::Deadline;
            }
            Exhausted::Work => {
                self.counts.work_budget += 1;
                self.last_status = MpcStatus::WorkBudget;
            }
        }
        self.last_solve_time = start.elapsed().as_secs_f64();
        u
    }

    /// The move of a step out of time or work. With the fast path on and a previous plan
    /// left to shift, two plans are scored by the QP's objective from this step's state
    /// `x0` ([`fast::Merit`]: each rolled out through the prediction model, completed by
    /// the unconstrained policy, projected onto the rotor box): the previous plan shifted
    /// by one more step, and the latest complete iterate of this step's solve (the
    /// unconstrained plan or the last active-set solve that finished). The iterate, when it
    /// scores better, becomes the plan (age 0, so that the next fallback shifts it) and is
    /// counted in [`StatusCounts::fallback_iterate`]. Otherwise, with no plan to shift
    /// (the iterate is then not used: applied in place of the LQR move on the envelope
    /// study's tumbling starts it lost the vehicle, docs/fastpath.md), and without the
    /// fast path, as [`Mpc::fallback_move`].
    fn out_of_budget_move(&mut self, t: f64, x: &State, x0: &State, frame: QpFrame) -> Input {
        let n = self.qp.layout.horizon;
        if self.settings.fast_path
            && self.fast.has_iterate()
            && self.plan_valid
            && self.plan_age + 1 < n
        {
            let first = self.plan_age + 1;
            let l = self.qp.layout;
            for (j, du) in self.fast.candidate_mut()[..n - first]
                .iter_mut()
                .enumerate()
            {
                let i0 = l.u(first + j);
                *du = Input::from_column_slice(&self.plan[i0..i0 + NU]);
            }
            let shifted = self.fast.rollout_candidate(x0, n - first);
            self.fast.load_iterate();
            let iterate = self.fast.rollout_candidate(x0, n);
            self.last_fallback_merits = Some((shifted, iterate));
            if iterate.better_than(&shifted) {
                let (us, xs) = (self.fast.candidate_inputs(), self.fast.candidate_states());
                write_plan(&mut self.plan, &l, us, xs);
                self.plan_age = 0;
                self.plan_frame = frame;
                self.lqr_fallback = false;
                self.counts.fallback_iterate += 1;
                return self.planned_move(0);
            }
        }
        self.fallback_move(t, x).0
    }

    /// Move `k` of the stored plan, in absolute thrust, projected onto the rotor box
    /// (the solver meets the bounds to its feasibility tolerance; the projection moves
    /// the command by at most that much).
    pub(super) fn planned_move(&self, k: usize) -> Input {
        let i0 = self.qp.layout.u(k);
        let mut u = self.lqr.design().u_hover;
        for i in 0..NU {
            u[i] = (u[i] + self.plan[i0 + i]).clamp(self.u_lo, self.u_hi);
        }
        u
    }

    pub(super) fn fallback(&mut self, t: f64, x: &State) -> Input {
        let (u, shifted) = self.fallback_move(t, x);
        if shifted {
            self.counts.fallback_shifted += 1;
            self.last_status = MpcStatus::FallbackShifted;
        } else {
            self.counts.fallback_lqr += 1;
            self.last_status = MpcStatus::FallbackLqr;
        }
        u
    }

    /// The move when no plan was solved at this step: the previous plan shifted by one
    /// more step (`true`) while one is left, else the saturated LQR move (`false`). Both
    /// are finite and within the rotor box.
    pub(super) fn fallback_move(&mut self, t: f64, x: &State) -> (Input, bool) {
        if self.plan_valid && self.plan_age + 1 < self.qp.layout.horizon {
            self.lqr_fallback = false;
            self.plan_age += 1;
            (self.planned_move(self.plan_age), true)
        } else {
            self.lqr_fallback = true;
            self.plan_valid = false;
            (self.lqr_move(t, x), false)
        }
    }

    /// The LQR move `u_hover - K (x - r(t))`, saturated to the rotor limits (N): the
    /// same law and gain as [`Lqr`] with this MPC's design. `x` is finite (checked by
    /// [`Mpc::control`]), so the move is.
    pub fn lqr_move(&self, t: f64, x: &State) -> Input {
        self.lqr.command(t, x).0
    }

    /// Change [`MpcSettings::deadline`] between steps (s; infinity for none), for a
    /// flight stack whose time per step changes in flight. Validated as in
    /// [`MpcSettings::validate`]: NaN, 0 or negative is
    /// [`CtrlError::InvalidSetting`] naming `deadline`, and the old value stays.
    pub fn set_deadline(&mut self, deadline: f64) -> Result<(), CtrlError> {
        let mut s = self.settings;
        s.deadline = deadline;
        s.validate()?;
        self.settings.deadline = deadline;
        self.calibrate_clarabel();
        Ok(())
    }

    /// Wall-clock time of the fastest Clarabel solve of this MPC that finished (s),
    /// `None` before one. With a deadline, Clarabel is not started when less time is
    /// left than this (the step answers with status [`MpcStatus::Deadline`] at once);
    /// before a solve finished, than the fastest time a call took to its first
    /// iteration.
    pub fn clarabel_fastest_solve(&self) -> Option<f64> {
        self.qp.fastest_solve()
    }
}
