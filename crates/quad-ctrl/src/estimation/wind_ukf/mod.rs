//! The quadrotor wind estimator: a 15-state UKF on the augmented model of the
//! report's eq. 6.17 (observability of its measurement sets: [`super::observability`]).
//!
//! # Augmented model
//! `z = [x (12); F (3)]`: the 12 states of [`quad_dyn::State`] and the external
//! inertial force `F = [F_x, F_y, F_z]` (N) acting on the centre of mass (the wind).
//! * Process model: one control period of RK4 on [`Quadrotor::derivative`] with the
//!   rotor thrusts `u` held (zero-order hold, as the plant sees them) and `F` as the
//!   external force, in [`WindUkfSettings::substeps`] equal steps. `F` is a random
//!   walk: `F_{k+1} = F_k + w_F`, `w_F ~ N(0, sigma_F^2 dt I)`
//!   ([`WindModel::RandomWalk`], the report's model and the default).
//! * [`WindModel::IntegratedRandomWalk`] (ANDI's default): the state grows by the
//!   wind's rate `D = F'` (N/s) to 18 components, `F_{k+1} = F_k + D_k dt + w_F`,
//!   `D_{k+1} = D_k + w_D`, and the plant step sees the period's mean force
//!   `F_k + D_k dt / 2` (exact for the velocity under a force ramp). A ramp in the
//!   wind is then followed without lag by a filter whose random walks are slow, so the
//!   estimates pass far less sensor noise (docs/controllers.md, "ANDI at hover").
//!   Every accessor below reports the `[x; F]` part; [`WindUkf::wind_rate`] the rate.
//! * Process noise: additive, diagonal, `Q = diag(sigma^2) dt` per block
//!   ([`ProcessNoise`], sigmas in unit/sqrt(s)).
//! * Measurement: `y = C z + v`, `C` picks the components of a [`MeasurementSet`];
//!   `R` = diag of the sensor noise variances ([`SensorNoise`]).
//!
//! # Which measurement set, and an erratum to the report
//! The report uses `y = [vx vy vz phidot thetadot psidot]` (eq. 6.16,
//! [`MeasurementSet::Report`]). With it the augmented system is **not observable**
//! ([`super::observability_rank`] = 9 of 15 at hover): nothing measures position (3
//! directions) or yaw (1), and a constant tilt cannot be told from a constant
//! horizontal wind, since both only produce the same horizontal acceleration:
//! `(d theta, d F_x) = (1, -m g)` and `(d phi, d F_y) = (1, m g)` (at yaw 0) leave every
//! measured signal unchanged. A filter on eq. 6.16 therefore splits the measured
//! acceleration into tilt and wind only through its prior: it works while it
//! dead-reckons the tilt from the measured rates with an exact model and a correct
//! initial attitude (on S1 open loop, from the true initial state, the wind RMS error
//! is 0.15 N against 0.12 N with the full set), but an initial tilt error of
//! 0.05 rad becomes a permanent wind bias of `m g 0.05 = 0.23 N` in hover
//! (`tests/estimation_wind.rs`). Along a manoeuvre with varying thrust the split
//! becomes weakly observable, which the hover rank does not show.
//! [`MeasurementSet::Full`] (position, velocity,
//! angles and rates, as from GPS/mocap + AHRS) makes the augmented system fully
//! observable (rank 15), and is the **default** ([`WindUkfSettings::default`]) and
//! the set ANDI uses.
//!
//! # Use
//! At every control instant `k`: `predict(u_{k-1})` with the thrusts applied over
//! the last period, then `update(y_k)` with the new measurement. At the first
//! instant (nothing applied yet) call only `update`.
//!
//! ```
//! use quad_ctrl::estimation::{WindUkf, WindUkfSettings};
//! use quad_dyn::{Params, Quadrotor, State};
//! let model = Quadrotor::new(Params::default()).unwrap();
//! let mut ukf = WindUkf::new(model, WindUkfSettings::default(), State::zeros()).unwrap();
//! ukf.predict(&model.hover_input()).unwrap();
//! ukf.update(&State::zeros()).unwrap();
//! // hovering exactly: the estimated wind stays near zero (sigma-point spread
//! // through the attitude nonlinearity leaves a few mN)
//! assert!(ukf.wind().norm() < 1e-2);
//! ```
//!
//! # Files
//! One concept per file: `augmented.rs` the 15-state model (its state layout and
//! [`AugmentedModel`]), `irw.rs` the 18-state one ([`IrwModel`]), `settings.rs` the
//! settings and the wind model they choose, `filter.rs` the [`WindUkf`] that runs either.

// Named by the documentation above.
#[cfg(doc)]
use super::measurement::{MeasurementSet, SensorNoise};
#[cfg(doc)]
use quad_dyn::Quadrotor;

mod augmented;
mod filter;
mod irw;
mod settings;

pub use augmented::{AugCov, AugState, AugmentedModel, FACTOR_ORDER, IDX_WIND, NZ};
pub use filter::WindUkf;
pub use irw::{IrwModel, IrwState, FACTOR_ORDER_IRW, IDX_WIND_RATE, NZI};
pub use settings::{BlockSigmas, ProcessNoise, WindModel, WindUkfSettings};
