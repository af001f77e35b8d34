//! Host package of the quadrs workspace: examples, benchmarks and end-to-end tests.
//! Re-exports the member crates for convenience.
pub use quad_ctrl;
pub use quad_dyn;
