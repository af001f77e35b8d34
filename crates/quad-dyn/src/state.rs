//! State and input layout, frames and units.
//!
//! # Frames
//! * Inertial frame: x forward (north), y left, **z up**; gravity is `-g` along z.
//! * Body frame: x towards rotor 1, y towards rotor 4, z along the thrust.
//! * Attitude: ZYX Tait–Bryan angles `eta = [phi, theta, psi]` (roll, pitch, yaw, rad);
//!   the body-to-inertial rotation is `R = Rz(psi) Ry(theta) Rx(phi)` (the matrix of the
//!   report's eq. 2.8, see `docs/model.md` for the erratum about its label).
//! * Wind and every external force are expressed in the inertial frame (N).
//!
//! # State `x` (12), as in the report's flight code
//! | index | symbol | unit |
//! |---|---|---|
//! | 0..3 | position `x, y, z` | m |
//! | 3..6 | velocity `vx, vy, vz` (inertial) | m/s |
//! | 6..9 | Euler angles `phi, theta, psi` | rad |
//! | 9..12 | Euler rates `phidot, thetadot, psidot` | rad/s |
//!
//! # Input `u` (4)
//! Rotor thrusts `f1..f4` in N (rotor numbering in [`crate::mixer`]).

use nalgebra::{SMatrix, SVector, Vector3};

/// Number of states.
pub const NX: usize = 12;
/// Number of inputs (rotor thrusts).
pub const NU: usize = 4;

/// Full state vector (see the module documentation for the layout).
pub type State = SVector<f64, NX>;
/// Rotor thrusts `[f1, f2, f3, f4]` (N).
pub type Input = SVector<f64, NU>;
/// Continuous or discrete state matrix.
pub type MatA = SMatrix<f64, NX, NX>;
/// Continuous or discrete input matrix.
pub type MatB = SMatrix<f64, NX, NU>;

/// Index of the first position component.
pub const IDX_POS: usize = 0;
/// Index of the first velocity component.
pub const IDX_VEL: usize = 3;
/// Index of the first Euler angle.
pub const IDX_EUL: usize = 6;
/// Index of the first Euler rate.
pub const IDX_RATE: usize = 9;

/// Named read access to the blocks of a [`State`].
pub trait StateExt {
    /// Position `[x, y, z]` (m, inertial).
    fn position(&self) -> Vector3<f64>;
    /// Velocity `[vx, vy, vz]` (m/s, inertial).
    fn velocity(&self) -> Vector3<f64>;
    /// Euler angles `[phi, theta, psi]` (rad).
    fn euler(&self) -> Vector3<f64>;
    /// Euler rates `[phidot, thetadot, psidot]` (rad/s).
    fn euler_rates(&self) -> Vector3<f64>;
    /// Build a state from its four blocks.
    fn from_blocks(
        pos: &Vector3<f64>,
        vel: &Vector3<f64>,
        euler: &Vector3<f64>,
        rates: &Vector3<f64>,
    ) -> Self;
}

impl StateExt for State {
    #[inline]
    fn position(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(IDX_POS).into_owned()
    }
    #[inline]
    fn velocity(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(IDX_VEL).into_owned()
    }
    #[inline]
    fn euler(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(IDX_EUL).into_owned()
    }
    #[inline]
    fn euler_rates(&self) -> Vector3<f64> {
        self.fixed_rows::<3>(IDX_RATE).into_owned()
    }
    fn from_blocks(
        pos: &Vector3<f64>,
        vel: &Vector3<f64>,
        euler: &Vector3<f64>,
        rates: &Vector3<f64>,
    ) -> Self {
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(IDX_POS).copy_from(pos);
        x.fixed_rows_mut::<3>(IDX_VEL).copy_from(vel);
        x.fixed_rows_mut::<3>(IDX_EUL).copy_from(euler);
        x.fixed_rows_mut::<3>(IDX_RATE).copy_from(rates);
        x
    }
}
