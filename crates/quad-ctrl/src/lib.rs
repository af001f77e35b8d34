//! # quad-ctrl
//!
//! Estimation, controllers, closed-loop simulation and studies for quadrs: LQR with
//! saturation, constrained linear MPC (a certified fast path ahead of Clarabel),
//! nonlinear dynamic inversion (NDI), the unscented Kalman filter and adaptive NDI
//! (ANDI) that compensates the estimated wind force.
//!
//! The modules are floors; each uses only the floors below it (`ARCHITECTURE.md`):
//!
//! | floor | module | what |
//! |---|---|---|
//! | 0 | [`error`], [`linalg`] | errors; Riccati and Lyapunov equations |
//! | 1 | [`estimation`] | what the controller knows: the generic UKF, the wind filter, measurement sets and sensor noise, observability |
//! | 2 | [`control`] | what the controller does: the [`Controller`] trait and LQR, NDI, ANDI, MPC, open loop |
//! | 3 | [`sim`] | flying it: scenario, sensors, the closed-loop runner, log and metrics |
//! | 4 | [`factory`] | any controller from its name and string-keyed options (Python, CLI, studies) |
//! | 5 | [`studies`] | many flights: the ultimate bound |
//!
//! A controller can be used on a vehicle without the simulator: nothing in
//! [`control`] or [`estimation`] imports [`sim`].

pub mod control;
pub mod error;
pub mod estimation;
pub mod factory;
pub mod linalg;
pub mod sim;
pub mod studies;

pub use control::{Controller, Observation};
pub use error::CtrlError;
