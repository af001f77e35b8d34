//! Floor 5, many flights: the ultimate-bound sweep of report sections 4.5 and 6.6
//! ([`bound`]). Controllers come from the [`crate::factory`] by name and options.

pub mod bound;

pub use bound::{ultimate_bound, ultimate_bound_with, BoundResult, BoundSettings};
