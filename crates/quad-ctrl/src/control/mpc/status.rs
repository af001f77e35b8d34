//! What one MPC step reports: the status it applied ([`MpcStatus`]), the solver path
//! that produced its plan ([`SolvePath`]), and the counters of both since the last reset
//! ([`StatusCounts`], [`PathCounts`]).

/// What the last [`Mpc`](super::Mpc) step applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MpcStatus {
    /// No step taken since construction or reset.
    #[default]
    NotRun,
    /// The QP was solved; its first move was applied.
    Solved,
    /// The QP failed; the previous plan shifted by the steps since it was computed was applied.
    FallbackShifted,
    /// The QP failed and no previous plan was left; the saturated LQR move was applied.
    FallbackLqr,
    /// The step's [`MpcSettings::deadline`](super::MpcSettings::deadline) passed before a plan was certified: the
    /// shifted previous plan, or, when none was left, the saturated LQR move, was applied.
    Deadline,
    /// The step's [`MpcSettings::max_work`](super::MpcSettings::max_work) ran out before a plan was certified: as on a
    /// deadline, the shifted previous plan or the saturated LQR move was applied.
    WorkBudget,
}

impl MpcStatus {
    /// Lower-case name (`"not_run"`, `"solved"`, `"fallback_shifted"`, `"fallback_lqr"`,
    /// `"deadline"`, `"work_budget"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::NotRun => "not_run",
            Self::Solved => "solved",
            Self::FallbackShifted => "fallback_shifted",
            Self::FallbackLqr => "fallback_lqr",
            Self::Deadline => "deadline",
            Self::WorkBudget => "work_budget",
        }
    }
}

/// Which solver produced a step's plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum SolvePath {
    /// No step yet.
    #[default]
    None,
    /// Fast path, unconstrained plan feasible (certified with zero multipliers).
    Unconstrained,
    /// Fast path, active-set plan certified by the KKT conditions.
    ActiveSet,
    /// Fast path, the interior-point tier (every row held; converged to its KKT
    /// tolerances).
    InteriorPoint,
    /// Clarabel (the fast path declined or is off).
    Clarabel,
}

impl SolvePath {
    /// Lower-case name (`"none"`, `"unconstrained"`, `"active_set"`, `"interior_point"`,
    /// `"clarabel"`).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Unconstrained => "unconstrained",
            Self::ActiveSet => "active_set",
            Self::InteriorPoint => "interior_point",
            Self::Clarabel => "clarabel",
        }
    }
}

/// How many steps each solver path answered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PathCounts {
    /// Steps answered by the unconstrained Riccati plan.
    pub unconstrained: u64,
    /// Steps answered by a certified active-set plan.
    pub active_set: u64,
    /// Of `active_set`, the steps whose first guess came from the ADMM predictor (cold
    /// starts, or a warm start that did not certify).
    pub admm: u64,
    /// Steps answered by the interior-point tier of the fast path.
    pub interior_point: u64,
    /// Steps on which Clarabel was called.
    pub clarabel: u64,
}

impl PathCounts {
    /// Share of steps answered by the fast path (0 when no step was taken).
    pub fn fast_share(&self) -> f64 {
        let fast = self.unconstrained + self.active_set + self.interior_point;
        let n = fast + self.clarabel;
        if n == 0 {
            0.0
        } else {
            fast as f64 / n as f64
        }
    }
}

/// Step counters since construction or the last [`Controller::reset`](crate::control::controller::Controller::reset).
///
/// `solved + fallback_shifted + fallback_lqr + deadline + work_budget` is the number of
/// steps; the solver-outcome counters (`max_iterations` .. `numerical`) split the
/// fallbacks of failed Clarabel solves by cause.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StatusCounts {
    /// Steps whose QP was solved.
    pub solved: u64,
    /// Steps that applied the shifted previous plan.
    pub fallback_shifted: u64,
    /// Steps that applied the saturated LQR move.
    pub fallback_lqr: u64,
    /// Steps whose deadline passed before a plan was certified ([`MpcStatus::Deadline`]).
    pub deadline: u64,
    /// Steps whose work budget ran out ([`MpcStatus::WorkBudget`]).
    pub work_budget: u64,
    /// Failed solves: iteration limit.
    pub max_iterations: u64,
    /// Failed solves: Clarabel's time limit (its share of the deadline) ran out; the step
    /// is also counted in `deadline`.
    pub time_limit: u64,
    /// Failed solves: primal or dual infeasible (possible with the hard vz bound).
    pub infeasible: u64,
    /// Failed solves: Clarabel reached only reduced accuracy (`AlmostSolved`).
    pub almost_solved: u64,
    /// Failed solves: numerical error, insufficient progress, non-finite solution, other.
    pub numerical: u64,
}

impl StatusCounts {
    /// Number of steps counted.
    pub fn steps(&self) -> u64 {
        self.solved + self.fallbacks()
    }

    /// Number of steps that did not apply a plan solved at that step (fallbacks, deadline
    /// and work-budget steps).
    pub fn fallbacks(&self) -> u64 {
        self.fallback_shifted + self.fallback_lqr + self.deadline + self.work_budget
    }
}
