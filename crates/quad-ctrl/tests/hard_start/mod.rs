//! The hover reference and the hard start shared by the deadline and fallback tests
//! (`mpc_deadline.rs`, `mpc_fallback.rs`).

use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_dyn::{AnyReference, Hover, Params, Quadrotor, State};

/// Hover at (0, 0, 10) m, the envelope study's reference.
pub fn reference() -> AnyReference {
    AnyReference::Hover(Hover {
        pos: quad_dyn::prelude::Vector3::new(0.0, 0.0, 10.0),
        yaw: 0.0,
    })
}

/// A hard start: 10 m below and 6 m aside, climbing, tilted and tumbling (rotor, vz,
/// tilt and rate bounds all active in the plan).
pub fn hard_state() -> State {
    let mut x = State::zeros();
    x[0] = 6.0;
    x[2] = 0.0;
    x[3] = -4.0;
    x[5] = 3.0;
    x[6] = 0.6;
    x[7] = -0.6;
    x[9] = 3.0;
    x[10] = -3.0;
    x[11] = 3.0;
    x
}

/// The MPC on [`reference`] with the default model.
pub fn mpc(settings: MpcSettings) -> Mpc {
    Mpc::new(
        Quadrotor::new(Params::default()).unwrap(),
        reference(),
        settings,
    )
    .unwrap()
}
