//! Settings of the wind filter: the wind model it runs ([`WindModel`]), the noise
//! densities and initial sigmas per block ([`BlockSigmas`]), [`WindUkfSettings`].

use super::augmented::{AugState, IDX_WIND, NZ};
use super::irw::NZI;
#[cfg(doc)]
use super::WindUkf;
use crate::error::CtrlError;
use crate::estimation::measurement::{MeasurementSet, SensorNoise};
use crate::estimation::ukf::{Covariance, SigmaPoints};
use nalgebra::SVector;

/// How the wind force evolves in the filter's model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindModel {
    /// `F_{k+1} = F_k + w_F` (report eq. 6.17): 15 states.
    RandomWalk,
    /// `F' = D`, `D` a random walk: 18 states (module documentation).
    IntegratedRandomWalk {
        /// Density of the wind rate's random walk (N/s per sqrt(s)), finite and > 0.
        rate_noise: f64,
        /// Initial standard deviation of the wind rate (N/s), finite and > 0.
        initial_rate_sigma: f64,
    },
}

impl WindModel {
    /// ANDI's default: rate random walk 0.02 N/s/sqrt(s), initial rate sigma 0.5 N/s
    /// (the S1 gust's rate peaks at 0.63 N/s; tuning in docs/controllers.md).
    pub const INTEGRATED_DEFAULT: Self = Self::IntegratedRandomWalk {
        rate_noise: 0.02,
        initial_rate_sigma: 0.5,
    };

    /// Name (`"random_walk"`, `"integrated"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::RandomWalk => "random_walk",
            Self::IntegratedRandomWalk { .. } => "integrated",
        }
    }

    /// Parse `"random_walk" | "integrated"` (the latter with
    /// [`WindModel::INTEGRATED_DEFAULT`]'s parameters).
    pub fn from_name(name: &str) -> Result<Self, CtrlError> {
        match name {
            "random_walk" => Ok(Self::RandomWalk),
            "integrated" => Ok(Self::INTEGRATED_DEFAULT),
            _ => Err(CtrlError::InvalidSetting {
                name: "wind_model",
                reason: "must be one of random_walk, integrated",
            }),
        }
    }

    fn validate(&self) -> Result<(), CtrlError> {
        match *self {
            Self::RandomWalk => Ok(()),
            Self::IntegratedRandomWalk {
                rate_noise,
                initial_rate_sigma,
            } => {
                if [rate_noise, initial_rate_sigma]
                    .iter()
                    .all(|v| v.is_finite() && *v > 0.0)
                {
                    Ok(())
                } else {
                    Err(CtrlError::InvalidSetting {
                        name: "wind_model",
                        reason: "rate_noise and initial_rate_sigma must be finite and > 0",
                    })
                }
            }
        }
    }
}

/// Standard deviations per block of the augmented state.
///
/// Used both for the process noise (units per sqrt(s): the per-step variance is
/// `sigma^2 dt`) and for the initial covariance (plain units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockSigmas {
    /// Position (m, or m/sqrt(s)).
    pub position: f64,
    /// Velocity (m/s, or m/s/sqrt(s)).
    pub velocity: f64,
    /// Euler angles (rad, or rad/sqrt(s)).
    pub angle: f64,
    /// Euler rates (rad/s, or rad/s/sqrt(s)).
    pub rate: f64,
    /// Wind force (N, or N/sqrt(s) for the random walk).
    pub wind: f64,
}

impl BlockSigmas {
    /// Sigma of each of the 15 augmented components.
    pub fn sigmas(&self) -> AugState {
        let mut s = AugState::zeros();
        for i in 0..3 {
            s[i] = self.position;
            s[3 + i] = self.velocity;
            s[6 + i] = self.angle;
            s[9 + i] = self.rate;
            s[IDX_WIND + i] = self.wind;
        }
        s
    }

    fn validate(&self, name: &'static str) -> Result<(), CtrlError> {
        if self.sigmas().iter().all(|v| v.is_finite() && *v > 0.0) {
            Ok(())
        } else {
            Err(CtrlError::InvalidSetting {
                name,
                reason: "every sigma must be finite and > 0",
            })
        }
    }
}

/// Process-noise densities (per sqrt(s)); `Q = diag(sigma^2) dt` per predict step.
pub type ProcessNoise = BlockSigmas;

/// Settings of [`WindUkf`]; every default is tuned for scenario S1 (see the tests
/// in `tests/estimation_wind.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindUkfSettings {
    /// Measured components. Default [`MeasurementSet::Full`] (wind observable).
    pub measurement: MeasurementSet,
    /// Nominal predict period, the control period (s). Default 0.02.
    pub dt: f64,
    /// RK4 steps per predict (>= 1). Default 1 (the model is smooth over 20 ms with
    /// the input held; 1 step is within 1e-6 of the 1 ms plant on S1).
    pub substeps: usize,
    /// Sigma points and weights. Default: the report's kappa form, `kappa = 1`.
    pub sigma_points: SigmaPoints,
    /// Process noise densities. Defaults: position 1e-3 m/sqrt(s), velocity 1e-2
    /// m/s/sqrt(s), angles 1e-3 rad/sqrt(s), rates 1e-2 rad/s/sqrt(s), wind random walk
    /// 0.3 N/sqrt(s) (tuned on S1: the gust changes at up to 0.63 N/s; larger values
    /// follow it with less lag but pass more sensor noise).
    pub process_noise: ProcessNoise,
    /// Sensor noise sigmas, the `R` of the update. Default: [`SensorNoise::default`]
    /// (the S1 sensors). The components of the chosen set must be > 0.
    pub sensor_noise: SensorNoise,
    /// Initial standard deviations. Defaults: position 0.1 m, velocity 0.1 m/s,
    /// angles 0.02 rad, rates 0.05 rad/s, wind 2 N.
    pub initial_sigma: BlockSigmas,
    /// How the wind evolves. Default [`WindModel::RandomWalk`] (report eq. 6.17);
    /// ANDI uses [`WindUkfSettings::integrated`].
    pub wind_model: WindModel,
}

impl Default for WindUkfSettings {
    fn default() -> Self {
        Self {
            measurement: MeasurementSet::Full,
            dt: 0.02,
            substeps: 1,
            sigma_points: SigmaPoints::default(),
            process_noise: BlockSigmas {
                position: 1e-3,
                velocity: 1e-2,
                angle: 1e-3,
                rate: 1e-2,
                wind: 0.3,
            },
            sensor_noise: SensorNoise::default(),
            initial_sigma: BlockSigmas {
                position: 0.1,
                velocity: 0.1,
                angle: 0.02,
                rate: 0.05,
                wind: 2.0,
            },
            wind_model: WindModel::RandomWalk,
        }
    }
}

impl WindUkfSettings {
    /// ANDI's filter: [`WindModel::INTEGRATED_DEFAULT`] with the wind force's own
    /// random walk slowed from 0.3 to 0.005 N/sqrt(s) (the wind rate's walk carries
    /// the gust) and the velocity's from 1e-2 to 1e-3 m/s/sqrt(s); the rest as
    /// [`WindUkfSettings::default`]. Tuned on the hover wobble
    /// and S1 (docs/controllers.md).
    pub fn integrated() -> Self {
        let d = Self::default();
        Self {
            wind_model: WindModel::INTEGRATED_DEFAULT,
            process_noise: BlockSigmas {
                velocity: 1e-3,
                wind: 0.005,
                ..d.process_noise
            },
            ..d
        }
    }

    /// Check every setting.
    pub fn validate(&self) -> Result<(), CtrlError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "dt",
                reason: "must be finite and > 0",
            });
        }
        if self.substeps == 0 {
            return Err(CtrlError::InvalidSetting {
                name: "substeps",
                reason: "must be >= 1",
            });
        }
        self.wind_model.validate()?;
        self.sigma_points.weights(self.dim())?;
        self.process_noise.validate("process_noise")?;
        self.initial_sigma.validate("initial_sigma")?;
        self.sensor_noise.validate()?;
        let s = self.sensor_noise.sigmas();
        if !self.measurement.indices().iter().all(|&i| s[i] > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "sensor_noise",
                reason: "every measured component needs a sigma > 0",
            });
        }
        Ok(())
    }

    /// Size of the filter's state: 15, or 18 with the wind rate.
    pub fn dim(&self) -> usize {
        match self.wind_model {
            WindModel::RandomWalk => NZ,
            WindModel::IntegratedRandomWalk { .. } => NZI,
        }
    }

    /// Per-component sigmas (process noise `q`, or initial `p0`) of an `N`-state filter.
    pub(super) fn sigmas<const N: usize>(&self, initial: bool) -> SVector<f64, N> {
        let (base, rate) = match (initial, self.wind_model) {
            (false, WindModel::IntegratedRandomWalk { rate_noise, .. }) => {
                (self.process_noise, rate_noise)
            }
            (
                true,
                WindModel::IntegratedRandomWalk {
                    initial_rate_sigma, ..
                },
            ) => (self.initial_sigma, initial_rate_sigma),
            (false, WindModel::RandomWalk) => (self.process_noise, 1.0),
            (true, WindModel::RandomWalk) => (self.initial_sigma, 1.0),
        };
        let b = base.sigmas();
        SVector::<f64, N>::from_fn(|i, _| if i < NZ { b[i] } else { rate })
    }

    pub(super) fn q<const N: usize>(&self, dt: f64) -> Result<Covariance<N>, CtrlError> {
        Covariance::from_sigmas(&(self.sigmas::<N>(false) * dt.sqrt()))
    }

    pub(super) fn p0<const N: usize>(&self) -> Result<Covariance<N>, CtrlError> {
        Covariance::from_sigmas(&self.sigmas::<N>(true))
    }
}
