//! Constrained linear MPC on Clarabel (report ch. 4), sparse, built once, allocation-free
//! on our side of every step.
//!
//! * Model: the hover linearization discretized by zero-order hold at the control period,
//!   `x_{k+1} = Ad x_k + Bd (u_k - u_hover)` ([`quad_dyn::discrete_hover_model`]).
//! * Cost: report eq. 4.30-4.31 weights, terminal weight from the DARE
//!   ([`crate::linalg::dare`]), so that with no constraint active the first move is the
//!   LQR move. Reference preview over the whole horizon (position, velocity, yaw).
//! * Constraints: rotor thrusts hard (eq. 4.29), `|vz| <= vz_max` at every predicted step
//!   (eq. 4.27-4.28), soft with an exact-penalty slack by default, hard as an option, or
//!   off (control constraints only, the report's Table 4.1).
//! * QP: states and inputs as variables, dynamics as equalities ([`QpLayout`]), written
//!   relative to the current reference position. Each step writes `q` and the first
//!   12 entries of `b` in place and calls Clarabel's `update_q` / `update_b` and `solve`.
//! * Fast path (default, [`MpcSettings::fast_path`]): the cached Riccati solve of
//!   [`fast`] answers first; its plan is returned only with a KKT certificate
//!   (unconstrained plan feasible, or an active set whose multipliers and primal
//!   feasibility check out). Otherwise Clarabel solves, and its active set warms the fast
//!   path for the next step. [`Mpc::path_counts`] tells which path answered how often.
//! * Offset-free option ([`MpcSettings::offset_free`]): a constant external force, the
//!   wind UKF's estimate, held over the horizon in the prediction (`docs/mpc.md`).
//! * Failure handling: on any solver status other than `Solved` the shifted previous plan
//!   is applied, or, when none is left, the LQR move saturated to the rotor limits. The
//!   command is always finite. [`Mpc::status_counts`] tells which happened how often.
//!
//! Allocation: our code allocates nothing per step; Clarabel 0.11.1 itself makes a small
//! constant number of allocations per solve (tested in `tests/mpc_alloc.rs`).

pub mod exact;
mod fallback;
pub mod fast;
mod frame;
mod handover;
mod inspect;
mod qp;
mod settings;
mod state_rows;
mod status;
mod step_data;

pub use frame::QpFrame;
pub use inspect::{QpData, QpSolution};
pub use qp::QpLayout;
pub use settings::{MpcSettings, DEFAULT_MAX_SHIFT, MAX_HORIZON, MAX_WORK, REPORT_Q, REPORT_R};
pub use state_rows::{RowKind, StateRow, StateRows, VzBound, MAX_STATE_ROWS};
pub use status::{MpcStatus, PathCounts, SolvePath, StatusCounts};

use super::allocation::allocate;
use super::attitude::realize_hover_moments;
use super::controller::{Controller, Observation};
use super::envelope::EnvelopeState;
use super::lqr::{Lqr, LqrDesign, LqrForm, LqrSettings};
use super::setpoint::{Setpoint, SETPOINT_COLUMNS};
use crate::error::{check_obs, CtrlError};
use crate::estimation::{WindEstimator, WindUkf, WindUkfSettings};
use clarabel::algebra::CscMatrix;
use clarabel::solver::SolverStatus;
use fast::{Constraint, DeclineReason, Exhausted, FastMpc, FastOutcome, StepBudget};
use nalgebra::{SMatrix, Vector3};
use qp::{ClarabelQp, LimitHit};
use quad_dyn::{
    discretize, linearize_hover, AnyReference, Input, MatA, MatB, Quadrotor, Reference, State, NU,
    NX,
};
use std::time::{Duration, Instant};

/// The constrained MPC controller (name `"mpc"`).
pub struct Mpc {
    settings: MpcSettings,
    model: Quadrotor,
    /// The LQ design (prediction model, terminal weight, gain) and the saturated LQR
    /// controller of the last fallback.
    lqr: Lqr,
    u_lo: f64,
    u_hi: f64,
    qp: ClarabelQp,
    /// Primal solution of the last solved QP (plan for the shifted fallback).
    plan: Vec<f64>,
    plan_valid: bool,
    /// Control steps since `plan` was computed.
    plan_age: usize,
    /// The frame the last solved QP was written in.
    plan_frame: QpFrame,
    last_status: MpcStatus,
    last_solver_status: SolverStatus,
    last_solve_time: f64,
    counts: StatusCounts,
    /// The certified fast path, ahead of Clarabel.
    fast: FastMpc,
    paths: PathCounts,
    last_path: SolvePath,
    last_fast_outcome: Option<FastOutcome>,
    /// Force input of the prediction model, ZOH over `dt` (`Ed`, 12 x 3).
    ed: SMatrix<f64, NX, 3>,
    /// External force held over the horizon (N), zero unless offset-free or set.
    disturbance: Vector3<f64>,
    /// The offset-free MPC's wind filter.
    wind: Option<WindEstimator>,
    /// The last command returned (N), hover before the first step.
    last_cmd: Input,
    /// Where the last state was with respect to `max_tilt` and the rate limit.
    envelope: EnvelopeState,
    /// The last command is the LQR fallback's, already realized at the real attitude.
    lqr_fallback: bool,
}

impl std::fmt::Debug for Mpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mpc")
            .field("settings", &self.settings)
            .field("layout", &self.qp.layout)
            .field("last_status", &self.last_status)
            .field("counts", &self.counts)
            .finish_non_exhaustive()
    }
}

impl Mpc {
    /// Build the MPC: validate the settings, discretize the hover model at `settings.dt`
    /// (linearized at the reference yaw at `t = 0`), solve the DARE, build the QP and the
    /// Clarabel solver once.
    pub fn new(
        model: Quadrotor,
        reference: AnyReference,
        settings: MpcSettings,
    ) -> Result<Self, CtrlError> {
        settings.validate()?;
        let r0 = reference.sample(0.0);
        check_obs("reference", r0.pos.as_slice())?;
        // in the heading frame the QP is the yaw-0 model whatever the heading
        let design_yaw = if settings.heading_frame { 0.0 } else { r0.yaw };
        let design = LqrDesign::new(&model, design_yaw, &settings.q, &settings.r, settings.dt)?;
        // force input G = dx'/dF = [0; I/m; 0; 0], ZOH over dt on the same hover model
        let (a_c, _) = linearize_hover(&model, r0.yaw);
        let mut g = SMatrix::<f64, NX, 3>::zeros();
        for i in 0..3 {
            g[(3 + i, i)] = 1.0 / model.params().mass;
        }
        let (_, ed) = discretize(&a_c, &g, settings.dt)?;
        let wind = if settings.offset_free {
            let ukf_settings = WindUkfSettings {
                dt: settings.dt,
                ..WindUkfSettings::default()
            };
            Some(WindEstimator::new(WindUkf::new(
                model,
                ukf_settings,
                State::zeros(),
            )?))
        } else {
            None
        };
        let p = model.params();
        let u_lo = settings.limits.thrust_min(p);
        let u_hi = settings.limits.thrust_max(p);
        let h = p.hover_thrust();
        let qp = ClarabelQp::new(
            &settings,
            &design.ad,
            &design.bd,
            &design.p,
            u_lo - h,
            u_hi - h,
        )?;
        let plan = vec![0.0; qp.layout.n];
        let fast = FastMpc::new(
            &design,
            &State::from_column_slice(&settings.q),
            &Input::from_column_slice(&settings.r),
            settings.horizon,
            u_lo - h,
            u_hi - h,
            &settings.state_rows(),
            settings.fast,
        )?;
        let mut mpc = Self {
            settings,
            model,
            lqr: Lqr::from_design(
                &model,
                Setpoint::new(reference, settings.dt, settings.horizon + 1),
                design,
                LqrSettings {
                    q: settings.q,
                    r: settings.r,
                    dt: settings.dt,
                    limits: settings.limits,
                    form: LqrForm::Envelope,
                    max_tilt: settings.max_tilt,
                    ..LqrSettings::default()
                },
            ),
            u_lo,
            u_hi,
            qp,
            plan,
            plan_valid: false,
            plan_age: 0,
            plan_frame: QpFrame::default(),
            last_status: MpcStatus::NotRun,
            last_solver_status: SolverStatus::Unsolved,
            last_solve_time: 0.0,
            counts: StatusCounts::default(),
            fast,
            paths: PathCounts::default(),
            last_path: SolvePath::None,
            last_fast_outcome: None,
            ed,
            disturbance: Vector3::zeros(),
            wind,
            last_cmd: model.hover_input(),
            envelope: EnvelopeState::NotRun,
            lqr_fallback: false,
        };
        mpc.calibrate_clarabel();
        Ok(mpc)
    }

    /// Compute the command for state `x` at time `t` (s). Same as [`Controller::step`]
    /// with `obs.state = x` (the MPC uses only the true state).
    pub fn control(&mut self, t: f64, x: &State) -> Result<Input, CtrlError> {
        let mut u = self.solve_step(t, x)?;
        // the LQR fallback is already realized at the real attitude (its envelope form
        // does both corrections itself); a QP move, planned or shifted, is not
        if !self.lqr_fallback && (self.settings.tilt_compensation || self.settings.exact_attitude) {
            u = self.realize(x, &u);
        }
        self.last_cmd = u;
        Ok(u)
    }

    /// The applied move for the QP's move `u` at the state `x`: with
    /// [`MpcSettings::exact_attitude`] its moments realized at the real attitude
    /// ([`crate::control::attitude`]), with [`MpcSettings::tilt_compensation`] its
    /// collective divided by `cos phi cos theta` (floored at `cos max_tilt`); allocated
    /// with priority to the moments, within the rotor box.
    fn realize(&self, x: &State, u: &Input) -> Input {
        let mixer = self.model.mixer();
        let mut w = mixer.wrench(u);
        if self.settings.exact_attitude {
            w = realize_hover_moments(&self.model, x, &w);
        }
        if self.settings.tilt_compensation {
            w[0] /= (x[6].cos() * x[7].cos()).max(self.settings.max_tilt.cos());
        }
        allocate(self.model.params(), self.u_lo, self.u_hi, &w).0
    }

    /// One step of [`Mpc::control`] without the bookkeeping of the last command.
    fn solve_step(&mut self, t: f64, x: &State) -> Result<Input, CtrlError> {
        let start = Instant::now();
        check_obs("state", x.as_slice())?;
        check_obs("time", &[t])?;
        let deadline = self.settings.deadline;
        let mut budget = StepBudget::new(
            deadline
                .is_finite()
                .then(|| start + Duration::from_secs_f64(deadline)),
            (self.settings.max_work > 0).then_some(self.settings.max_work),
        );
        self.lqr.reference_mut().begin_step(t);
        self.envelope = EnvelopeState::of(x, self.settings.max_tilt, self.settings.max_rate);
        // 1. The QP data of this step (reference preview in q, Ad x0 in b; the same
        //    references, in the same frame, for the fast path).
        let mut x0 = State::zeros();
        let frame = self.write_qp(t, x, &mut x0);
        // 2. The certified fast path: an unconstrained or active-set plan whose KKT
        //    conditions hold is the QP's optimum; otherwise Clarabel solves.
        if self.settings.fast_path {
            let outcome = self.fast.solve_within(&x0, &mut budget);
            self.last_fast_outcome = Some(outcome);
            let answered = match outcome {
                FastOutcome::Unconstrained => {
                    self.paths.unconstrained += 1;
                    Some(SolvePath::Unconstrained)
                }
                FastOutcome::ActiveSet {
                    admm_iterations, ..
                } => {
                    self.paths.active_set += 1;
                    self.paths.admm += u64::from(admm_iterations > 0);
                    Some(SolvePath::ActiveSet)
                }
                FastOutcome::InteriorPoint { .. } => {
                    self.paths.interior_point += 1;
                    Some(SolvePath::InteriorPoint)
                }
                FastOutcome::Declined(_) => None,
            };
            if let Some(path) = answered {
                self.last_path = path;
                self.store_fast_plan();
                let u = self.accept_plan(frame);
                self.last_solve_time = start.elapsed().as_secs_f64();
                return Ok(u);
            }
            match outcome {
                FastOutcome::Declined(DeclineReason::Deadline) => {
                    return Ok(self.out_of_budget(t, x, start, Exhausted::Deadline));
                }
                FastOutcome::Declined(DeclineReason::WorkBudget) => {
                    return Ok(self.out_of_budget(t, x, start, Exhausted::Work));
                }
                _ => {}
            }
        }
        // 3. Clarabel, with the time and work left.
        let time_left = if deadline.is_finite() {
            deadline - start.elapsed().as_secs_f64()
        } else {
            f64::INFINITY
        };
        // A solve that cannot finish in the time left is not started: it could only stop
        // at the deadline without a plan, overrunning it by its start (equilibration,
        // the KKT factorization and the starting point: up to 4.6 ms of thread CPU at
        // N = 200 on the recorded hard states under an 8 ms deadline) or an iteration.
        // "Cannot" is judged by the fastest solve that finished so far, else by the
        // fastest start.
        if time_left <= 0.0 || time_left < self.qp.shortest_possible_solve() {
            return Ok(self.out_of_budget(t, x, start, Exhausted::Deadline));
        }
        let iter_left = u32::try_from(budget.work_left()).unwrap_or(u32::MAX);
        if iter_left == 0 {
            return Ok(self.out_of_budget(t, x, start, Exhausted::Work));
        }
        let (status, hit) = self.qp.solve_within(time_left, iter_left);
        self.last_solver_status = status;
        self.paths.clarabel += 1;
        self.last_path = SolvePath::Clarabel;
        let sol = &self.qp.solver.solution;
        let u = if status == SolverStatus::Solved && sol.x.iter().all(|v| v.is_finite()) {
            self.plan.copy_from_slice(&sol.x);
            if self.settings.fast_path {
                self.hand_active_set_to_fast_path();
            }
            self.accept_plan(frame)
        } else {
            match (status, hit) {
                (_, LimitHit::Time) | (SolverStatus::MaxTime, _) => {
                    self.counts.time_limit += 1;
                    return Ok(self.out_of_budget(t, x, start, Exhausted::Deadline));
                }
                (_, LimitHit::Iterations) => {
                    return Ok(self.out_of_budget(t, x, start, Exhausted::Work));
                }
                (SolverStatus::MaxIterations, _) => self.counts.max_iterations += 1,
                (
                    SolverStatus::PrimalInfeasible
                    | SolverStatus::DualInfeasible
                    | SolverStatus::AlmostPrimalInfeasible
                    | SolverStatus::AlmostDualInfeasible,
                    _,
                ) => self.counts.infeasible += 1,
                (SolverStatus::AlmostSolved, _) => self.counts.almost_solved += 1,
                _ => self.counts.numerical += 1,
            }
            // 4. Fallback: shifted previous plan, else saturated LQR.
            self.fallback(t, x)
        };
        self.last_solve_time = start.elapsed().as_secs_f64();
        Ok(u)
    }

    /// Hold the external force `f` (N, inertial frame) over the horizon of the following
    /// solves: `x_{k+1} = Ad x_k + Bd du_k + Ed f`. With [`MpcSettings::offset_free`] each
    /// [`Controller::step`] overwrites it with the UKF's estimate. Non-finite: an error.
    pub fn set_disturbance(&mut self, f: Vector3<f64>) -> Result<(), CtrlError> {
        check_obs("disturbance", f.as_slice())?;
        self.disturbance = f;
        Ok(())
    }

    /// The external force held over the horizon (N).
    pub fn disturbance(&self) -> Vector3<f64> {
        self.disturbance
    }

    /// Steps on which the offset-free MPC's wind filter applied a fallback
    /// ([`WindEstimator`]).
    pub fn estimator_failures(&self) -> u64 {
        self.wind.as_ref().map_or(0, |w| w.fallbacks())
    }

    /// `self.plan` holds a new optimal primal vector written in `frame`: make it the
    /// current plan and return its first move.
    fn accept_plan(&mut self, frame: QpFrame) -> Input {
        self.lqr_fallback = false;
        self.plan_valid = true;
        self.plan_age = 0;
        self.plan_frame = frame;
        self.counts.solved += 1;
        self.last_status = MpcStatus::Solved;
        self.planned_move(0)
    }

    /// Hold `position` (m), yaw 0, from the next step on ([`Setpoint::set_hover`]).
    pub fn set_hover(&mut self, position: &Vector3<f64>) -> Result<(), CtrlError> {
        self.lqr.set_hover(position)
    }

    /// Track setpoint rows `[x y z vx vy vz yaw]` (m, m/s, rad), one per stage from the
    /// next step; fewer than `N + 1` rows hold the last ([`Setpoint::set_reference`]).
    pub fn set_reference(&mut self, rows: &[[f64; SETPOINT_COLUMNS]]) -> Result<(), CtrlError> {
        self.lqr.set_reference(rows)
    }
}

impl Controller for Mpc {
    fn name(&self) -> &'static str {
        "mpc"
    }

    /// With [`MpcSettings::offset_free`], first the wind UKF filters `obs.measurement`
    /// with `obs.last_input` and its force estimate becomes the prediction's disturbance;
    /// then [`Mpc::control`] on `obs.state`.
    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        if let Some(wind) = self.wind.as_mut() {
            wind.observe(&obs.measurement, &obs.last_input, &self.last_cmd);
            // the estimator keeps its estimate finite whenever the measurement is
            self.disturbance = wind.wind();
            if !self.disturbance.iter().all(|v| v.is_finite()) {
                self.disturbance = Vector3::zeros();
            }
        }
        self.control(t, &obs.state)
    }

    fn wind_estimate(&self) -> Option<Vector3<f64>> {
        self.wind.as_ref().map(|_| self.disturbance)
    }

    /// Forget the plan, the last status and every counter.
    fn reset(&mut self) {
        self.plan_valid = false;
        self.plan_age = 0;
        self.last_status = MpcStatus::NotRun;
        self.last_solver_status = SolverStatus::Unsolved;
        self.last_solve_time = 0.0;
        self.counts = StatusCounts::default();
        self.paths = PathCounts::default();
        self.last_path = SolvePath::None;
        self.last_fast_outcome = None;
        self.disturbance = Vector3::zeros();
        if let Some(w) = self.wind.as_mut() {
            w.reset();
        }
        self.last_cmd = self.lqr.design().u_hover;
        self.envelope = EnvelopeState::NotRun;
        self.lqr_fallback = false;
        self.fast.set_active_set(
            core::iter::empty(),
            core::iter::empty::<(usize, usize, bool)>(),
        );
    }

    fn fallback_count(&self) -> u64 {
        self.counts.fallbacks()
    }

    fn envelope(&self) -> EnvelopeState {
        self.envelope
    }
}
