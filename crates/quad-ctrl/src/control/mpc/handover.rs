//! The hand-over between the MPC's two solvers: the fast path's plan written into the
//! QP's variable layout, and Clarabel's active set given to the fast path as its next
//! guess (module documentation of [`super`]).

use super::*;

impl Mpc {
    /// Copy the fast path's plan into `self.plan` in the QP's variable layout: the
    /// moves `du_k` and the states `x_{k+1}` relative to the origin, which is all a plan
    /// is read for (its first move, the shifted moves of a fallback, `predicted_state`,
    /// `planned_input`). The slack entries are left as they were: nothing reads them
    /// (Clarabel takes no warm start), and at N = 50 writing them was 29 k instructions
    /// a step, more than the rest of an unconstrained step's bookkeeping (docs/fastpath.md,
    /// "S1 medians after issue 11").
    pub(super) fn store_fast_plan(&mut self) {
        let l = self.qp.layout;
        let us = self.fast.inputs();
        let xs = self.fast.states();
        for k in 0..l.horizon {
            let iu = l.u(k);
            self.plan[iu..iu + NU].copy_from_slice(us[k].as_slice());
            let ix = l.x(k + 1);
            self.plan[ix..ix + NX].copy_from_slice(xs[k + 1].as_slice());
        }
    }

    /// After a Clarabel solve, give its active set to the fast path as the next guess.
    /// A row is active when its slack is below `ACTIVE_SLACK` and its multiplier exceeds
    /// its slack; a soft bound whose slack variable is positive is relaxed.
    pub(super) fn hand_active_set_to_fast_path(&mut self) {
        const ACTIVE_SLACK: f64 = 1e-7;
        let l = self.qp.layout;
        let sol = &self.qp.solver.solution;
        let (s, z, xv) = (&sol.s, &sol.z, &sol.x);
        let active_row = |r: usize| s[r] < ACTIVE_SLACK && z[r] > s[r];
        let rotors = (0..l.horizon).flat_map(move |k| {
            (0..NU).flat_map(move |i| {
                let r = l.rotor_row + 2 * NU * k + 2 * i;
                let up = active_row(r).then_some(Constraint::Rotor { k, i, upper: true });
                let lo = active_row(r + 1).then_some(Constraint::Rotor { k, i, upper: false });
                [up, lo].into_iter().flatten()
            })
        });
        // per state row: its index among the soft rows (for its slack variable)
        let rows = l.rows;
        let soft_index =
            move |j: usize| rows.as_slice()[..j].iter().filter(|r| r.is_soft()).count();
        let is_relaxed = move |k: usize, j: usize| {
            rows.as_slice()[j]
                .rho
                .is_some_and(|rho| xv[l.slack(k, soft_index(j))] > ACTIVE_SLACK * rho)
        };
        let state_rows = (1..=l.horizon).flat_map(move |k| {
            (0..rows.len()).flat_map(move |j| {
                let r = l.state_row(k, j);
                let held = !is_relaxed(k, j);
                let up = (held && active_row(r)).then_some(Constraint::Row {
                    k,
                    row: j,
                    upper: true,
                });
                let lo = (held && active_row(r + 1)).then_some(Constraint::Row {
                    k,
                    row: j,
                    upper: false,
                });
                [up, lo].into_iter().flatten()
            })
        });
        let relaxed = (1..=l.horizon).flat_map(move |k| {
            (0..rows.len())
                .filter(move |&j| is_relaxed(k, j))
                .map(move |j| {
                    let x = State::from_column_slice(&xv[l.x(k)..l.x(k) + NX]);
                    (k, j, rows.as_slice()[j].value(&x) > 0.0)
                })
        });
        self.fast.set_active_set(rotors.chain(state_rows), relaxed);
    }
}
