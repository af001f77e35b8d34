//! Floor 2, what the controller does: the [`Controller`] trait every controller
//! implements, and the controllers: [`lqr`] (report ch. 4, with saturation), [`mpc`]
//! (constrained linear MPC, ch. 4), [`ndi`] (dynamic inversion, ch. 5), [`andi`]
//! (NDI on the wind filter's estimates, ch. 6.3) and [`open_loop`] (the uncontrolled
//! baseline). [`envelope`] holds the limits they share (tilt, rate) and the envelope
//! state they report. Controllers use [`crate::estimation`], never [`crate::sim`].

pub mod allocation;
pub mod andi;
pub mod attitude;
pub mod controller;
pub mod envelope;
pub mod heading;
pub mod lqr;
pub mod mpc;
pub mod ndi;
pub mod open_loop;
pub mod setpoint;

pub use controller::{Controller, Observation};
pub use envelope::EnvelopeState;
pub use setpoint::Setpoint;
