//! # quad-dyn
//!
//! The quadrotor model of the quadrs project: the report's 12-state
//! Euler–Lagrange model (with its moment-mapping erratum fixed), the mixer,
//! RK4 integration, the figure-8 and hover references, wind disturbances and
//! the hover linearization with zero-order-hold discretization.
//!
//! Everything on the per-step path uses nalgebra static types and performs no
//! heap allocation.
//!
//! ```
//! use quad_dyn::prelude::*;
//! let model = Quadrotor::new(Params::default()).unwrap();
//! let x = State::zeros();
//! let u = model.hover_input();
//! // hover is an equilibrium
//! let dx = model.derivative(&x, &u, &Vector3::zeros());
//! assert!(dx.norm() < 1e-12);
//! let x1 = rk4_step(&model, &x, &u, &Vector3::zeros(), DEFAULT_PLANT_DT);
//! assert!(x1.norm() < 1e-12);
//! ```
//!
//! # Without the standard library
//! With the default feature `std` off the crate is `#![no_std]` (float functions from
//! libm): `cargo build -p quad-dyn --no-default-features`. The zero-order hold
//! ([`discretize`], [`discrete_hover_model`]) builds a dynamic matrix at setup and
//! needs the `alloc` feature then; everything else, the model, RK4, references, wind
//! and the hover linearization, is allocation-free and always there.
#![cfg_attr(not(feature = "std"), no_std)]

pub mod actuator;
pub mod error;
pub mod integrator;
pub mod linearize;
mod math;
pub mod mixer;
pub mod model;
pub mod params;
pub mod reference;
pub mod state;
pub mod wind;

pub use actuator::RotorLag;
pub use error::DynError;
pub use integrator::{rk4_generic, rk4_step, DEFAULT_PLANT_DT};
#[cfg(feature = "alloc")]
pub use linearize::{discrete_hover_model, discretize};
pub use linearize::{expm, jacobians_fd, linearize_hover};
pub use mixer::{Mixer, RotorLimits, Wrench};
pub use model::{euler_rate_matrix, rotation, Quadrotor};
pub use params::Params;
pub use reference::{AnyReference, Figure8, Hover, RefPoint, Reference};
pub use state::{Input, MatA, MatB, State, StateExt, NU, NX};
pub use wind::{BandLimited, Disturbance, ForceNoise, WindProfile};

/// Everything a user of the model usually needs.
pub mod prelude {
    #[cfg(feature = "alloc")]
    pub use crate::{discrete_hover_model, discretize};
    pub use crate::{
        linearize_hover, rk4_step, AnyReference, Disturbance, DynError, Figure8, Hover, Input,
        Mixer, Params, Quadrotor, RefPoint, Reference, RotorLag, RotorLimits, State, StateExt,
        WindProfile, DEFAULT_PLANT_DT, NU, NX,
    };
    pub use nalgebra::{Matrix3, SMatrix, SVector, Vector3, Vector4};
}
