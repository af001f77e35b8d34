//! Read-only views of the MPC: its last step (status, path, plan, frame, timing), its
//! counters, its QP and Clarabel's solution, its design; for logging, tests and the
//! bindings. Changing a setting or the reference lives in [`super`].

use super::*;

/// Borrowed view of the QP as last solved, unscaled: minimise `1/2 z^T P z + q^T z`
/// subject to `A z + s = b`, `s` in `{0}^{n_eq} x R_+^{m - n_eq}`.
#[derive(Debug, Clone, Copy)]
pub struct QpData<'a> {
    /// Upper triangle of `P` (CSC, `n x n`).
    pub p: &'a CscMatrix<f64>,
    /// Linear cost (`n`).
    pub q: &'a [f64],
    /// Constraint matrix (CSC, `m x n`).
    pub a: &'a CscMatrix<f64>,
    /// Right-hand side (`m`).
    pub b: &'a [f64],
    /// Number of leading equality rows.
    pub n_eq: usize,
    /// Variable and row layout.
    pub layout: QpLayout,
}

/// Borrowed view of Clarabel's last solution: primal `x`, dual `z` and slack `s`.
#[derive(Debug, Clone, Copy)]
pub struct QpSolution<'a> {
    /// Primal solution (`n`).
    pub x: &'a [f64],
    /// Dual solution (`m`), `z >= 0` on the inequality rows.
    pub z: &'a [f64],
    /// Slacks (`m`), `s = b - A x`.
    pub s: &'a [f64],
    /// Solver status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl Mpc {
    /// What the fast path answered at the last step (`None` before the first step or
    /// with the fast path off): the certificate, or why it declined.
    pub fn last_fast_outcome(&self) -> Option<FastOutcome> {
        self.last_fast_outcome
    }

    /// Which solver answered each step since construction or reset.
    pub fn path_counts(&self) -> PathCounts {
        self.paths
    }

    /// The certified fast path (read only): its last plan, active set and multipliers.
    pub fn fast_path(&self) -> &FastMpc {
        &self.fast
    }

    /// Which solver answered the last step.
    pub fn last_path(&self) -> SolvePath {
        self.last_path
    }

    /// The QP of the last step with its frame: `x_QP = Rz(-heading)(x - origin)` in
    /// position and velocity, yaw relative to the heading (see [`MpcSettings::heading_frame`]
    /// and [`MpcSettings::max_position_error`]).
    pub fn last_frame(&self) -> QpFrame {
        self.plan_frame
    }

    /// The first move of the current plan (N), within the rotor box: what the QP (or the
    /// fallback) chose, before the applied command realizes it at the real attitude
    /// ([`MpcSettings::exact_attitude`], [`MpcSettings::tilt_compensation`]). `None`
    /// without a plan.
    pub fn qp_move(&self) -> Option<Input> {
        self.plan_valid.then(|| self.planned_move(self.plan_age))
    }

    /// The last command returned (N); the hover thrusts before the first step.
    pub fn last_command(&self) -> Input {
        self.last_cmd
    }

    /// Wall-clock time of the last step's QP update and solve, fallback included (s).
    pub fn last_solve_time(&self) -> f64 {
        self.last_solve_time
    }

    /// What the last step applied.
    pub fn last_status(&self) -> MpcStatus {
        self.last_status
    }

    /// Clarabel's status of the last solve.
    pub fn last_solver_status(&self) -> SolverStatus {
        self.last_solver_status
    }

    /// Step counters since construction or reset.
    pub fn status_counts(&self) -> StatusCounts {
        self.counts
    }

    /// The settings.
    pub fn settings(&self) -> &MpcSettings {
        &self.settings
    }

    /// The model.
    pub fn model(&self) -> &Quadrotor {
        &self.model
    }

    /// The reference tracked (built-in or set at run time).
    pub fn reference(&self) -> &Setpoint {
        self.lqr.reference()
    }

    /// The prediction model `(Ad, Bd)` at `settings.dt`.
    pub fn prediction_model(&self) -> (&MatA, &MatB) {
        (&self.lqr.design().ad, &self.lqr.design().bd)
    }

    /// Terminal weight `P` (DARE solution) and LQR gain `K` (`u = u_hover - K (x - r)`).
    pub fn terminal_weight_and_gain(&self) -> (&MatA, &SMatrix<f64, NU, NX>) {
        (&self.lqr.design().p, &self.lqr.design().k)
    }

    /// Rotor thrust bounds `(min, max)` per rotor (N).
    pub fn thrust_bounds(&self) -> (f64, f64) {
        (self.u_lo, self.u_hi)
    }

    /// The QP as last written (unscaled), for inspection and independent checks.
    pub fn qp_data(&self) -> QpData<'_> {
        QpData {
            p: &self.qp.p,
            q: &self.qp.q,
            a: &self.qp.a,
            b: &self.qp.b,
            n_eq: self.qp.layout.n_eq,
            layout: self.qp.layout,
        }
    }

    /// Clarabel's last solution (whatever its status).
    pub fn qp_solution(&self) -> QpSolution<'_> {
        let s = &self.qp.solver.solution;
        QpSolution {
            x: &s.x,
            z: &s.z,
            s: &s.s,
            status: s.status,
            iterations: s.iterations,
        }
    }

    /// Predicted state `x_k`, `k = 1..=N`, of the current plan, in absolute coordinates.
    /// `None` without a valid plan or for `k` out of range.
    pub fn predicted_state(&self, k: usize) -> Option<State> {
        if !self.plan_valid || k == 0 || k > self.qp.layout.horizon {
            return None;
        }
        let i0 = self.qp.layout.x(k);
        Some(
            self.plan_frame
                .state_out(&State::from_column_slice(&self.plan[i0..i0 + NX])),
        )
    }

    /// Planned input `u_k`, `k = 0..N-1`, of the current plan (N, not projected).
    pub fn planned_input(&self, k: usize) -> Option<Input> {
        if !self.plan_valid || k >= self.qp.layout.horizon {
            return None;
        }
        let i0 = self.qp.layout.u(k);
        Some(self.lqr.design().u_hover + Input::from_column_slice(&self.plan[i0..i0 + NU]))
    }
}
