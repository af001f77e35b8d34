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
