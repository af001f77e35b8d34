//! What a fast-path solve returns: which tier answered, or why it declined.

use super::budget::Exhausted;

/// Which path answered, or why the fast path declined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FastOutcome {
    /// The unconstrained plan is feasible: certified optimal with zero multipliers.
    Unconstrained,
    /// An active set passed the KKT check after `corrections` corrections.
    ActiveSet {
        /// Corrections made after the first guess.
        corrections: usize,
        /// Size of the final active set.
        active: usize,
        /// ADMM iterations that predicted the first guess (0: the guess came from the
        /// previous step or from the unconstrained plan).
        admm_iterations: usize,
    },
    /// The interior-point tier converged (every row's residuals and complementarity
    /// within tolerance, the interior-point tier's module documentation, `fast/ipm/`) after `iterations` iterations.
    InteriorPoint {
        /// Interior-point iterations.
        iterations: usize,
        /// Rows found active at the answer (rotor and state rows).
        active: usize,
        /// Whether the answer is the polish's (the exact solution on the active rows the
        /// iterate identified, `fast/ipm/polish.rs`) rather than the iterate itself.
        polished: bool,
    },
    /// The fast path gave up; the caller must solve with the QP solver.
    Declined(DeclineReason),
}

/// Why the fast path declined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeclineReason {
    /// More active constraints than [`FastSettings::max_active`](super::FastSettings::max_active).
    TooManyActive,
    /// KKT not satisfied within [`FastSettings::max_corrections`](super::FastSettings::max_corrections) corrections.
    NoCertificate,
    /// The Schur complement was not positive definite (dependent active rows).
    Degenerate,
    /// Non-finite data.
    NonFinite,
    /// The step's deadline passed ([`StepBudget`](super::StepBudget)).
    Deadline,
    /// The step's work budget ran out ([`StepBudget`](super::StepBudget)).
    WorkBudget,
}

impl From<Exhausted> for DeclineReason {
    fn from(e: Exhausted) -> Self {
        match e {
            Exhausted::Deadline => Self::Deadline,
            Exhausted::Work => Self::WorkBudget,
        }
    }
}
