//! Floor 1, what the controller knows: the generic allocation-free UKF ([`ukf`]), the
//! 15-state wind filter of report eq. 6.17 ([`wind_ukf`]) and the way a controller drives
//! it once per control instant ([`wind_estimator`]), what is measured and how noisy
//! ([`measurement`]), and the observability analysis of the measurement sets
//! ([`observability`], analysis code, not run time).

pub mod measurement;
pub mod observability;
pub mod ukf;
pub mod wind_estimator;
pub mod wind_ukf;

pub use measurement::{MeasurementSet, SensorNoise};
pub use observability::{
    augmented_hover_jacobian, observability_matrix, observability_rank,
    observability_singular_values, output_matrix, unobservable_directions, OBSERVABILITY_RTOL,
};
pub use wind_estimator::WindEstimator;
pub use wind_ukf::{
    AugCov, AugState, AugmentedModel, BlockSigmas, IrwModel, IrwState, ProcessNoise, WindModel,
    WindUkf, WindUkfSettings, FACTOR_ORDER, FACTOR_ORDER_IRW, IDX_WIND, IDX_WIND_RATE, NZ, NZI,
};
