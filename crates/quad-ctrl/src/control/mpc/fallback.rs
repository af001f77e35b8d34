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
    /// shifted previous plan, else the saturated LQR move, with status
    /// [`MpcStatus::Deadline`] or [`MpcStatus::WorkBudget`].
    pub(super) fn out_of_budget(
        &mut self,
        t: f64,
        x: &State,
        start: Instant,
        why: Exhausted,
    ) -> Input {
        let (u, _) = self.fallback_move(t, x);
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
    /// more step (`true`) while one is left and it has been shifted fewer than
    /// [`MpcSettings::max_shift`] times, else the saturated LQR move (`false`). Both are
    /// finite and within the rotor box.
    pub(super) fn fallback_move(&mut self, t: f64, x: &State) -> (Input, bool) {
        let last = self.settings.max_shift.min(self.qp.layout.horizon - 1);
        if self.plan_valid && self.plan_age < last {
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
