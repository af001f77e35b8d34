//! The envelope study: does a controller recover from hard starts across a stated
//! envelope, and how?
//!
//! # Starts ([`EnvelopeSettings`], seeded)
//! Per reference (a hover point or the figure-8), each start is the reference state at a
//! start time `t0` plus an offset:
//! * position offset uniform in the ball of radius `position_radius` (10 m);
//! * velocity offset uniform in the ball of radius `velocity_radius` (5 m/s);
//! * roll and pitch uniform in `+-max_angle` (0.6 rad), Euler rates uniform in
//!   `+-max_rate` (3 rad/s), yaw uniform in `(-pi, pi]`;
//! * `t0` uniform in `[0, t0_max)` (100 s), so the start meets the gust (S1's, on by
//!   default) at any phase and the figure-8 anywhere on its path;
//!
//! plus the named corners of [`StartKind`] (far away moving away with and against the
//! gust's peak, below, above falling, climbing, tumbling, yawed).
//!
//! # Recovered ([`Outcome`])
//! Each start is flown for `duration` (25 s) and compared with the same controller's
//! **nominal run**: the same scenario and `t0`, started on the reference. A start is
//! recovered when
//! 1. the vehicle never flips (tilt `< pi/2` throughout),
//! 2. the supervision ([`crate::sim::monitor`]) never ends the run,
//! 3. over the last `settle_window` (5 s) the position stays within `tolerance` (0.3 m)
//!    of the nominal run's,
//! 4. after the first `tilt_grace` (1 s) the tilt stays within the controller's
//!    `max_tilt + tilt_margin` (0.05 rad).
//!
//! Comparing with the nominal run rather than the reference keeps a controller's own
//! steady tracking error under the gust out of the recovery test.
//!
//! # Excluded starts (a stated rule, never by hand)
//! A start that no controller can recover within a controller's configured limits in
//! `exclusion_time` (15 s) is excluded for that controller: with a vertical-speed bound
//! `vz_max` (the MPC with state constraints), when a vehicle moving vertically at
//! `vz_max` toward the reference altitude from the start altitude does not meet the
//! reference's altitude within 15 s. (The tilt limit allows horizontal accelerations of
//! `g tan(max_tilt)` = 22 m/s^2 at the default, which closes 10 m at 5 m/s in under 2 s,
//! so it excludes nothing.)
//!
//! # Files
//! One concept per file: `start.rs` the starts (kinds, random draws, corners),
//! `settings.rs` the settings, `outcome.rs` how a start is judged (the exclusion rule,
//! the recovery criteria), `result.rs` the study's result and its rates, `study.rs` the
//! flights (one start, the whole study, a range of it).

mod outcome;
mod result;
mod settings;
mod start;
mod study;

pub use outcome::{excluded, judge, Failure, Outcome};
pub use result::{EnvelopeResult, KindSummary};
pub use settings::{EnvelopeSettings, MAX_STARTS};
pub use start::{start_count, starts, Start, StartKind};
pub use study::{envelope, envelope_range, fly};
