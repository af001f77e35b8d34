//! [`WindUkf`], the filter of either wind model: one generic UKF of 15 or 18 states
//! with its noise covariances, updated from a measurement set.

use super::augmented::{AugCov, AugState, AugmentedModel, FACTOR_ORDER, IDX_WIND, NZ};
use super::irw::{IrwModel, FACTOR_ORDER_IRW, IDX_WIND_RATE, NZI};
use super::settings::{WindModel, WindUkfSettings};
use crate::error::CtrlError;
use crate::estimation::measurement::{MeasurementSet, FULL_IDX, REPORT_IDX};
use crate::estimation::ukf::{Covariance, MeasurementModel, ProcessModel, Ukf};
use nalgebra::{SMatrix, SVector, Vector3};
use quad_dyn::{Input, Quadrotor, State, NX};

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
