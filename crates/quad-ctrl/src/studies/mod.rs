//! Floor 5, many flights: the ultimate-bound sweep of report sections 4.5 and 6.6
//! ([`bound`]) and the flight-envelope study ([`mod@envelope`]). Controllers come from the
//! [`crate::factory`] by name and options.

pub mod bound;
pub mod envelope;

pub use bound::{
    ultimate_bound, ultimate_bound_par, ultimate_bound_with, BoundResult, BoundSettings,
};
pub use envelope::{
    envelope, envelope_range, start_count, EnvelopeResult, EnvelopeSettings, Outcome, StartKind,
};

use crate::CtrlError;

/// Run `work` on rayon's global pool (`workers` = None) or on a pool of `workers`
/// threads (at least 1) started for it: the one place a study sizes its threads.
pub(crate) fn on_workers<T: Send, E: Send + From<CtrlError>>(
    workers: Option<usize>,
    work: impl FnOnce() -> Result<T, E> + Send,
) -> Result<T, E> {
    match workers {
        None => work(),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|_| {
                E::from(CtrlError::InvalidSetting {
                    name: "workers",
                    reason: "the thread pool could not be started",
                })
            })?
            .install(work),
    }
}
