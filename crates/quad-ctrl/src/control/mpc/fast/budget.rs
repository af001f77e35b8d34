//! The limit of one MPC step: a wall-clock deadline and a deterministic work budget
//! ([`super::super::MpcSettings::deadline`], [`super::super::MpcSettings::max_work`]).
//!
//! One unit of work is one factorization of the active-set solve (the first solve and
//! every correction), one ADMM iteration, or one Clarabel iteration. The budget is
//! charged before the work is done, so a step never does more than `max_work` units;
//! the deadline is read between units, inside the Schur complement's gather and factorization
//! (every 16 rows) and after every ADMM iteration,
//! so a step overruns it by at most one unit of the cheap tiers (one Riccati pass or 16
//! rows of the factorization) or one Clarabel iteration (docs/fastpath.md, "Deadline").

use std::time::Instant;

/// Why a step stopped before finishing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exhausted {
    /// The wall-clock deadline passed.
    Deadline,
    /// The work budget ran out.
    Work,
}

/// The deadline and work budget of one step (allocation-free, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepBudget {
    deadline: Option<Instant>,
    work_left: u64,
    limited: bool,
}

impl Default for StepBudget {
    fn default() -> Self {
        Self::unlimited()
    }
}

impl StepBudget {
    /// No deadline, no work budget.
    pub fn unlimited() -> Self {
        Self {
            deadline: None,
            work_left: u64::MAX,
            limited: false,
        }
    }

    /// A deadline (`None`: none) and a work budget (`None`: none).
    pub fn new(deadline: Option<Instant>, max_work: Option<u64>) -> Self {
        Self {
            deadline,
            work_left: max_work.unwrap_or(u64::MAX),
            limited: max_work.is_some(),
        }
    }

    /// Whether the deadline has passed (false without one).
    #[inline]
    pub fn expired(&self) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }

    /// The deadline, if any.
    pub fn deadline(&self) -> Option<Instant> {
        self.deadline
    }

    /// Work units left (`u64::MAX` without a budget).
    pub fn work_left(&self) -> u64 {
        self.work_left
    }

    /// Whether a work budget is set.
    pub fn has_work_budget(&self) -> bool {
        self.limited
    }

    /// Take `units` of work before doing it: `Err` when the deadline has passed or fewer
    /// units are left (then nothing is taken).
    #[inline]
    pub fn charge(&mut self, units: u64) -> Result<(), Exhausted> {
        if self.expired() {
            return Err(Exhausted::Deadline);
        }
        if self.work_left < units {
            return Err(Exhausted::Work);
        }
        if self.limited {
            self.work_left -= units;
        }
        Ok(())
    }

    /// Up to `want` units for an iterative method that stops by itself: the units it may
    /// take (at least 1 unless the budget is exhausted, then `Err`).
    #[inline]
    pub fn grant(&self, want: usize) -> Result<usize, Exhausted> {
        if self.expired() {
            return Err(Exhausted::Deadline);
        }
        if self.work_left == 0 {
            return Err(Exhausted::Work);
        }
        Ok(want.min(usize::try_from(self.work_left).unwrap_or(usize::MAX)))
    }

    /// Record `units` of work done under a [`StepBudget::grant`].
    #[inline]
    pub fn spend(&mut self, units: usize) {
        if self.limited {
            self.work_left = self.work_left.saturating_sub(units as u64);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn work_is_charged_exactly_and_refused_beyond() {
        let mut b = StepBudget::new(None, Some(3));
        assert_eq!(b.charge(2), Ok(()));
        assert_eq!(b.charge(2), Err(Exhausted::Work));
        assert_eq!(b.grant(10), Ok(1));
        b.spend(1);
        assert_eq!(b.grant(10), Err(Exhausted::Work));
        let mut u = StepBudget::unlimited();
        assert_eq!(u.charge(u64::MAX), Ok(()));
        assert_eq!(u.work_left(), u64::MAX);
    }

    #[test]
    fn a_past_deadline_refuses_everything() {
        let mut b = StepBudget::new(Some(Instant::now()), None);
        std::thread::sleep(Duration::from_millis(1));
        assert_eq!(b.charge(1), Err(Exhausted::Deadline));
        assert_eq!(b.grant(1), Err(Exhausted::Deadline));
    }
}
