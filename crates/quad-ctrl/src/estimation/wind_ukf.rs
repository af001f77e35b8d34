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

use super::measurement::{MeasurementSet, SensorNoise, FULL_IDX, REPORT_IDX};
use super::ukf::{map_set, Covariance, MeasurementModel, ProcessModel, SigmaPoints, SigmaSet, Ukf};
use crate::error::CtrlError;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use quad_dyn::{Input, Quadrotor, State, NX};

/// Size of the augmented state `z = [x; F]`.
pub const NZ: usize = NX + 3;
/// Augmented state `[x (12); F_wind (3)]`.
pub type AugState = SVector<f64, NZ>;
/// Augmented covariance.
pub type AugCov = SMatrix<f64, NZ, NZ>;
/// Index of the first wind-force component in [`AugState`].
pub const IDX_WIND: usize = NX;
const IDX_VEL: usize = 3;
const IDX_EUL: usize = 6;
/// Size of the state with the wind rate, `[x (12); F (3); D (3)]`
/// ([`WindModel::IntegratedRandomWalk`]).
pub const NZI: usize = NZ + 3;
/// State `[x; F; D]` of [`WindModel::IntegratedRandomWalk`].
pub type IrwState = SVector<f64, NZI>;
/// Index of the first wind-rate component in [`IrwState`].
pub const IDX_WIND_RATE: usize = NZ;
/// Cholesky order of the 18-state filter (as [`FACTOR_ORDER`], the wind rate last).
pub const FACTOR_ORDER_IRW: [usize; NZI] =
    [6, 7, 8, 9, 10, 11, 0, 1, 2, 3, 4, 5, 12, 13, 14, 15, 16, 17];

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

/// Cholesky order of [`WindUkf`]: attitude (angles, rates) first, then position,
/// velocity, wind, so that the last 9 columns of the factor leave the attitude
/// untouched (see [`AugmentedModel`]'s `propagate_set`).
pub const FACTOR_ORDER: [usize; NZ] = [6, 7, 8, 9, 10, 11, 0, 1, 2, 3, 4, 5, 12, 13, 14];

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
    fn sigmas<const N: usize>(&self, initial: bool) -> SVector<f64, N> {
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

    fn q<const N: usize>(&self, dt: f64) -> Result<Covariance<N>, CtrlError> {
        Covariance::from_sigmas(&(self.sigmas::<N>(false) * dt.sqrt()))
    }

    fn p0<const N: usize>(&self) -> Result<Covariance<N>, CtrlError> {
        Covariance::from_sigmas(&self.sigmas::<N>(true))
    }
}

/// The augmented process model: RK4 of the quadrotor with the force held, force constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentedModel {
    /// The quadrotor.
    pub model: Quadrotor,
    /// RK4 steps per propagation (>= 1).
    pub substeps: usize,
}

impl ProcessModel<NZ> for AugmentedModel {
    type Input = Input;

    fn propagate(&self, z: &AugState, u: &Input, dt: f64) -> AugState {
        let f = z.fixed_rows::<3>(IDX_WIND).into_owned();
        let mut x: State = z.fixed_rows::<NX>(0).into_owned();
        let n = self.substeps.max(1);
        let h = dt / n as f64;
        for _ in 0..n {
            x = quad_dyn::rk4_step(&self.model, &x, u, &f, h);
        }
        let mut out = *z;
        out.fixed_rows_mut::<NX>(0).copy_from(&x);
        out
    }

    fn input_is_finite(&self, u: &Input) -> bool {
        u.iter().all(|v| v.is_finite())
    }

    /// Exact shortcut: the attitude dynamics do not depend on position, velocity or
    /// force, and the translational dynamics are linear in them
    /// (`p' = v`, `m v' = R e3 T - A v + F - m g e3`). A point whose angles and rates
    /// equal the centre's therefore follows the centre's attitude trajectory, and RK4
    /// maps its translational offset `(dp, dv, dF)` linearly (the RK4 polynomial of the
    /// linear part, per axis). Such points cost a 3 x 3 product instead of an RK4
    /// run; [`WindUkf`] orders its Cholesky factor so that 18 of the 30 non-centre
    /// points are of this kind. Equal to the point-by-point propagation to rounding
    /// (tested).
    fn propagate_set(&self, xs: &SigmaSet<NZ, NZ>, u: &Input, dt: f64) -> SigmaSet<NZ, NZ> {
        let c = self.propagate(&xs.center, u, dt);
        let phi = self.translational_map(dt);
        let att0 = xs.center.fixed_rows::<6>(IDX_EUL);
        let map = |x: &AugState| -> AugState {
            if x.fixed_rows::<6>(IDX_EUL) == att0 {
                let d = x - xs.center;
                let mut y = c;
                for a in 0..3 {
                    let dz = Vector3::new(d[a], d[IDX_VEL + a], d[IDX_WIND + a]);
                    y[a] += phi.row(0).dot(&dz.transpose());
                    y[IDX_VEL + a] += phi.row(1).dot(&dz.transpose());
                    y[IDX_WIND + a] = x[IDX_WIND + a];
                }
                y
            } else {
                self.propagate(x, u, dt)
            }
        };
        map_set(xs, map)
    }
}

impl AugmentedModel {
    /// Per-axis RK4 map of the linear translational part over `dt` in
    /// `substeps` steps: `[dp, dv, dF] -> [dp, dv]` (rows 0, 1; row 2 is `dF`).
    fn translational_map(&self, dt: f64) -> Matrix3<f64> {
        let p = self.model.params();
        let n = self.substeps.max(1);
        let h = dt / n as f64;
        #[rustfmt::skip]
        let a = Matrix3::new(
            0.0, 1.0, 0.0,
            0.0, -p.drag / p.mass, 1.0 / p.mass,
            0.0, 0.0, 0.0,
        ) * h;
        let a2 = a * a;
        let step = Matrix3::identity() + a + a2 * 0.5 + a2 * a / 6.0 + a2 * a2 / 24.0;
        let mut phi = Matrix3::identity();
        for _ in 0..n {
            phi = step * phi;
        }
        phi
    }
}

/// The 18-state process model of [`WindModel::IntegratedRandomWalk`]: RK4 of the
/// quadrotor with the period's mean force `F + D dt / 2` held, then `F += D dt`, `D`
/// constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrwModel {
    /// The 15-state model (quadrotor and substeps).
    pub base: AugmentedModel,
}

impl ProcessModel<NZI> for IrwModel {
    type Input = Input;

    fn propagate(&self, z: &IrwState, u: &Input, dt: f64) -> IrwState {
        let d = z.fixed_rows::<3>(IDX_WIND_RATE).into_owned();
        let f = z.fixed_rows::<3>(IDX_WIND).into_owned() + d * (0.5 * dt);
        let mut x: State = z.fixed_rows::<NX>(0).into_owned();
        let n = self.base.substeps.max(1);
        let h = dt / n as f64;
        for _ in 0..n {
            x = quad_dyn::rk4_step(&self.base.model, &x, u, &f, h);
        }
        let mut out = *z;
        out.fixed_rows_mut::<NX>(0).copy_from(&x);
        for a in 0..3 {
            out[IDX_WIND + a] += d[a] * dt;
        }
        out
    }

    fn input_is_finite(&self, u: &Input) -> bool {
        u.iter().all(|v| v.is_finite())
    }

    /// The shortcut of [`AugmentedModel`]'s `propagate_set`: a point with the centre's
    /// angles and rates differs from it linearly, with the force offset
    /// `dF + dD dt / 2` held over the period.
    fn propagate_set(&self, xs: &SigmaSet<NZI, NZI>, u: &Input, dt: f64) -> SigmaSet<NZI, NZI> {
        let c = self.propagate(&xs.center, u, dt);
        let phi = self.base.translational_map(dt);
        let att0 = xs.center.fixed_rows::<6>(IDX_EUL);
        let map = |x: &IrwState| -> IrwState {
            if x.fixed_rows::<6>(IDX_EUL) == att0 {
                let d = x - xs.center;
                let mut y = c;
                for a in 0..3 {
                    let df = d[IDX_WIND + a] + d[IDX_WIND_RATE + a] * (0.5 * dt);
                    let dz = Vector3::new(d[a], d[IDX_VEL + a], df);
                    y[a] += phi.row(0).dot(&dz.transpose());
                    y[IDX_VEL + a] += phi.row(1).dot(&dz.transpose());
                    y[IDX_WIND + a] = x[IDX_WIND + a] + x[IDX_WIND_RATE + a] * dt;
                    y[IDX_WIND_RATE + a] = x[IDX_WIND_RATE + a];
                }
                y
            } else {
                self.propagate(x, u, dt)
            }
        };
        map_set(xs, map)
    }
}

/// Linear selection `y = z[idx]`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Select<const M: usize>([usize; M]);

impl<const N: usize, const M: usize> MeasurementModel<N, M> for Select<M> {
    #[inline]
    fn measure(&self, z: &SVector<f64, N>) -> SVector<f64, M> {
        SVector::<f64, M>::from_fn(|i, _| z[self.0[i]])
    }

    fn linear_map(&self) -> Option<SMatrix<f64, M, N>> {
        let mut h = SMatrix::<f64, M, N>::zeros();
        for (row, &i) in self.0.iter().enumerate() {
            h[(row, i)] = 1.0;
        }
        Some(h)
    }
}

/// One filter of either size with its noise covariances.
#[derive(Debug, Clone, PartialEq)]
struct Part<const N: usize> {
    ukf: Ukf<N>,
    q: Covariance<N>,
    p0: Covariance<N>,
}

impl<const N: usize> Part<N> {
    fn new(settings: &WindUkfSettings, x0: &State, order: [usize; N]) -> Result<Self, CtrlError> {
        let p0 = settings.p0::<N>()?;
        let ukf =
            Ukf::new(augment::<N>(x0)?, p0, settings.sigma_points)?.with_factor_order(order)?;
        Ok(Self {
            ukf,
            q: settings.q::<N>(settings.dt)?,
            p0,
        })
    }

    fn update(
        &mut self,
        set: MeasurementSet,
        y_full: &State,
        r_report: &Covariance<6>,
        r_full: &Covariance<12>,
    ) -> Result<f64, CtrlError> {
        match set {
            MeasurementSet::Report => {
                let y = SVector::<f64, 6>::from_fn(|i, _| y_full[REPORT_IDX[i]]);
                self.ukf.update(&Select(REPORT_IDX), &y, r_report)
            }
            MeasurementSet::Full => {
                let y = SVector::<f64, 12>::from_fn(|i, _| y_full[FULL_IDX[i]]);
                self.ukf.update(&Select(FULL_IDX), &y, r_full)
            }
        }
    }

    fn predict_dt<F: ProcessModel<N, Input = Input>>(
        &mut self,
        model: &F,
        u: &Input,
        dt: f64,
        nominal_dt: f64,
    ) -> Result<(), CtrlError> {
        if (dt - nominal_dt).abs() <= 0.0 {
            self.ukf.predict(model, u, dt, &self.q)
        } else {
            let q = self.q.scaled(dt / nominal_dt)?;
            self.ukf.predict(model, u, dt, &q)
        }
    }
}

/// The filter of either wind model. (Built once per filter and used in place on the
/// real-time path, so the variants are not boxed: no allocation, no indirection.)
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
enum Filter {
    Rw(Part<NZ>),
    Irw(Part<NZI>),
}

/// The wind-estimating UKF (report ch. 6.3): 15 states on [`AugmentedModel`], or 18
/// on [`IrwModel`] ([`WindUkfSettings::wind_model`]).
#[derive(Debug, Clone, PartialEq)]
pub struct WindUkf {
    filter: Filter,
    process: AugmentedModel,
    settings: WindUkfSettings,
    r_report: Covariance<6>,
    r_full: Covariance<12>,
    last_nis: f64,
}

impl WindUkf {
    /// A filter at state `x0` with zero wind (and wind rate) and the initial covariance
    /// of `settings`.
    pub fn new(model: Quadrotor, settings: WindUkfSettings, x0: State) -> Result<Self, CtrlError> {
        settings.validate()?;
        let s = settings.sensor_noise.sigmas();
        // Unmeasured components get a placeholder sigma of 1 (never used by their set).
        let pick = |i: usize| if s[i] > 0.0 { s[i] } else { 1.0 };
        let r_report =
            Covariance::from_sigmas(&SVector::<f64, 6>::from_fn(|i, _| pick(REPORT_IDX[i])))?;
        let r_full =
            Covariance::from_sigmas(&SVector::<f64, 12>::from_fn(|i, _| pick(FULL_IDX[i])))?;
        let filter = match settings.wind_model {
            WindModel::RandomWalk => Filter::Rw(Part::new(&settings, &x0, FACTOR_ORDER)?),
            WindModel::IntegratedRandomWalk { .. } => {
                Filter::Irw(Part::new(&settings, &x0, FACTOR_ORDER_IRW)?)
            }
        };
        Ok(Self {
            filter,
            process: AugmentedModel {
                model,
                substeps: settings.substeps,
            },
            r_report,
            r_full,
            settings,
            last_nis: 0.0,
        })
    }

    /// Time update over the nominal period [`WindUkfSettings::dt`] with the thrusts
    /// `u` (N) applied over it. State unchanged on error: non-finite `u`, or
    /// ([`CtrlError::Numerical`]) a sigma point at the Euler-angle singularity
    /// `theta = +-pi/2`, which only a covariance grown by tens of seconds of
    /// predicts without updates reaches; the next update shrinks it again.
    pub fn predict(&mut self, u: &Input) -> Result<(), CtrlError> {
        let dt = self.settings.dt;
        self.predict_nominal(u, dt)
    }

    fn predict_nominal(&mut self, u: &Input, dt: f64) -> Result<(), CtrlError> {
        let nominal = self.settings.dt;
        match &mut self.filter {
            Filter::Rw(f) => f.predict_dt(&self.process, u, dt, nominal),
            Filter::Irw(f) => f.predict_dt(&IrwModel { base: self.process }, u, dt, nominal),
        }
    }

    /// Time update over `dt` (s), the process noise scaled to `dt`.
    pub fn predict_dt(&mut self, u: &Input, dt: f64) -> Result<(), CtrlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "dt",
                reason: "must be finite and > 0",
            });
        }
        self.predict_nominal(u, dt)
    }

    /// Measurement update with a measurement in state layout; only the components
    /// of the configured set are used (and must be finite; the others may hold
    /// anything, NaN included). State unchanged on error.
    pub fn update(&mut self, y_full: &State) -> Result<(), CtrlError> {
        let set = self.settings.measurement;
        let nis = match &mut self.filter {
            Filter::Rw(f) => f.update(set, y_full, &self.r_report, &self.r_full)?,
            Filter::Irw(f) => f.update(set, y_full, &self.r_report, &self.r_full)?,
        };
        self.last_nis = nis;
        Ok(())
    }

    /// Estimated quadrotor state.
    pub fn state(&self) -> State {
        self.augmented_state().fixed_rows::<NX>(0).into_owned()
    }

    /// Estimated external (wind) force (N, inertial).
    pub fn wind(&self) -> Vector3<f64> {
        self.augmented_state()
            .fixed_rows::<3>(IDX_WIND)
            .into_owned()
    }

    /// Estimated rate of the wind force (N/s, inertial); zero with
    /// [`WindModel::RandomWalk`].
    pub fn wind_rate(&self) -> Vector3<f64> {
        match &self.filter {
            Filter::Rw(_) => Vector3::zeros(),
            Filter::Irw(f) => f.ukf.state().fixed_rows::<3>(IDX_WIND_RATE).into_owned(),
        }
    }

    /// Estimated augmented state `[x; F]` (the wind rate, if any: [`WindUkf::wind_rate`]).
    pub fn augmented_state(&self) -> AugState {
        match &self.filter {
            Filter::Rw(f) => *f.ukf.state(),
            Filter::Irw(f) => f.ukf.state().fixed_rows::<NZ>(0).into_owned(),
        }
    }

    /// Covariance of the augmented state `[x; F]`.
    pub fn covariance(&self) -> AugCov {
        match &self.filter {
            Filter::Rw(f) => *f.ukf.covariance(),
            Filter::Irw(f) => f.ukf.covariance().fixed_view::<NZ, NZ>(0, 0).into_owned(),
        }
    }

    /// Whether the estimate (wind rate included) is finite.
    pub fn is_finite(&self) -> bool {
        match &self.filter {
            Filter::Rw(f) => f.ukf.state().iter().all(|v| v.is_finite()),
            Filter::Irw(f) => f.ukf.state().iter().all(|v| v.is_finite()),
        }
    }

    /// Restart at `x0` with zero wind and the initial covariance; counters cleared.
    pub fn reset(&mut self, x0: &State) -> Result<(), CtrlError> {
        match &mut self.filter {
            Filter::Rw(f) => f.ukf.reset(augment::<NZ>(x0)?, f.p0)?,
            Filter::Irw(f) => f.ukf.reset(augment::<NZI>(x0)?, f.p0)?,
        }
        self.last_nis = 0.0;
        Ok(())
    }

    /// Covariance repairs (jitter or reset) since construction or the last reset.
    pub fn recoveries(&self) -> u64 {
        match &self.filter {
            Filter::Rw(f) => f.ukf.recoveries(),
            Filter::Irw(f) => f.ukf.recoveries(),
        }
    }

    /// Normalized innovation squared of the last update (chi-square with
    /// `settings.measurement.dim()` degrees of freedom when the filter is consistent).
    pub fn last_nis(&self) -> f64 {
        self.last_nis
    }

    /// The settings.
    pub fn settings(&self) -> &WindUkfSettings {
        &self.settings
    }

    /// The 15-state process model (the 18-state one is [`IrwModel`] around it).
    pub fn process_model(&self) -> &AugmentedModel {
        &self.process
    }

    /// Overwrite the whole covariance with `scale` times the identity, unchecked (a
    /// non-positive `scale` makes it invalid: how tests exercise the recovery).
    pub fn set_covariance_unchecked(&mut self, scale: f64) {
        match &mut self.filter {
            Filter::Rw(f) => f
                .ukf
                .set_covariance_unchecked(SMatrix::<f64, NZ, NZ>::identity() * scale),
            Filter::Irw(f) => f
                .ukf
                .set_covariance_unchecked(SMatrix::<f64, NZI, NZI>::identity() * scale),
        }
    }
}

fn augment<const N: usize>(x0: &State) -> Result<SVector<f64, N>, CtrlError> {
    if !x0.iter().all(|v| v.is_finite()) {
        return Err(CtrlError::NonFiniteObservation { what: "state" });
    }
    let mut z = SVector::<f64, N>::zeros();
    z.fixed_rows_mut::<NX>(0).copy_from(x0);
    Ok(z)
}
