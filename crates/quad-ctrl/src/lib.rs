//! # quad-ctrl
//!
//! Estimation, controllers, closed-loop simulation and metrics for quadrs:
//! LQR with saturation, constrained linear MPC on Clarabel, nonlinear dynamic
//! inversion (NDI), the unscented Kalman filter and adaptive NDI (ANDI) that
//! compensates the estimated wind force.
//!
//! Every controller implements [`Controller`]; [`sim`] runs them in closed loop
//! on scenario S1 ([`scenario`]) or any variant of it.

pub mod andi;
pub mod bound;
pub mod controller;
pub mod error;
pub mod estimation;
pub mod factory;
pub mod fastpath;
pub mod linalg;
pub mod lqr;
pub mod metrics;
pub mod mpc;
pub mod ndi;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod ukf;

pub use controller::{Controller, Observation};
pub use error::CtrlError;
