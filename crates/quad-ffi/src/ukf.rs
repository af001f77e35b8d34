//! The 15-state wind UKF (`quad_ctrl::estimation::WindUkf`, report eq. 6.17) behind
//! `QuadrsUkf`.

use crate::error::{
    clear_out, free_handle, guard, opaque, out_ptr, publish, read_array, read_finite,
    read_settings, with_handle, with_handle_ref, write_array, Fail, Handle, QuadrsCode,
};
use crate::model::{read_model, QuadrsParams};
use core::ffi::c_int;
use quad_ctrl::estimation::{
    BlockSigmas, MeasurementSet, SensorNoise, WindModel, WindUkf, WindUkfSettings,
};
use quad_ctrl::CtrlError;
use quad_dyn::{Input, State};

/// Which state components the filter measures (`QuadrsUkfSettings.measurement`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuadrsMeasurement {
    /// Position, velocity, Euler angles and rates (12): the wind is observable. Default.
    Full = 0,
    /// The report's eq. 6.16: velocity and Euler rates (6); position, yaw and the
    /// tilt/wind split are not observable (docs/estimation.md).
    Report = 1,
}

/// How the filter models the wind (`QuadrsUkfSettings.wind_model`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QuadrsWindModel {
    /// `F_{k+1} = F_k + w_F` (report eq. 6.17): 15 states. The standalone filter's default.
    RandomWalk = 0,
    /// `F' = D`, `D` a random walk: 18 states (ANDI's default; `wind_rate_noise`,
    /// `initial_wind_rate_sigma`). ANDI only: the standalone filter's outputs are sized
    /// for the 15-state model.
    Integrated = 1,
}

/// Standard deviations per block of the augmented state `[x; F]`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsBlockSigmas {
    /// Position (m; per sqrt(s) as process noise).
    pub position: f64,
    /// Velocity (m/s; per sqrt(s) as process noise).
    pub velocity: f64,
    /// Euler angles (rad; per sqrt(s) as process noise).
    pub angle: f64,
    /// Euler rates (rad/s; per sqrt(s) as process noise).
    pub rate: f64,
    /// Wind force (N; per sqrt(s) as process noise: a random walk).
    pub wind: f64,
}

impl From<BlockSigmas> for QuadrsBlockSigmas {
    fn from(b: BlockSigmas) -> Self {
        Self {
            position: b.position,
            velocity: b.velocity,
            angle: b.angle,
            rate: b.rate,
            wind: b.wind,
        }
    }
}

impl From<QuadrsBlockSigmas> for BlockSigmas {
    fn from(b: QuadrsBlockSigmas) -> Self {
        Self {
            position: b.position,
            velocity: b.velocity,
            angle: b.angle,
            rate: b.rate,
            wind: b.wind,
        }
    }
}

/// Sensor-noise standard deviations (the filter's `R`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsSensorNoise {
    /// Position (m). Default 0.02.
    pub position: f64,
    /// Velocity (m/s). Default 0.05.
    pub velocity: f64,
    /// Euler angles (rad). Default 0.005.
    pub angle: f64,
    /// Euler rates (rad/s). Default 0.02.
    pub rate: f64,
}

/// Settings of the wind UKF (alone, or ANDI's). Start from
/// [`quadrs_ukf_settings_default`] (it sets `struct_size`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrsUkfSettings {
    /// `sizeof(QuadrsUkfSettings)`, set by [`quadrs_ukf_settings_default`].
    pub struct_size: usize,
    /// Predict period = control period (s), finite and > 0. Default 0.02.
    pub dt: f64,
    /// RK4 steps per predict, >= 1. Default 1.
    pub substeps: usize,
    /// A [`QuadrsMeasurement`]. Default `QUADRS_MEASUREMENT_FULL`.
    pub measurement: c_int,
    /// Process-noise densities per block (units per sqrt(s)), finite and > 0. Defaults
    /// 1e-3 m, 1e-2 m/s, 1e-3 rad, 1e-2 rad/s, 0.3 N.
    pub process_noise: QuadrsBlockSigmas,
    /// Initial standard deviations, finite and > 0. Defaults 0.1 m, 0.1 m/s, 0.02 rad,
    /// 0.05 rad/s, 2 N.
    pub initial_sigma: QuadrsBlockSigmas,
    /// Sensor noise; each measured block's sigma finite and > 0.
    pub sensor_noise: QuadrsSensorNoise,
    /// A [`QuadrsWindModel`]. Default `QUADRS_WIND_MODEL_RANDOM_WALK` (ANDI's:
    /// `QUADRS_WIND_MODEL_INTEGRATED`, see `quadrs_andi_settings_default`).
    pub wind_model: c_int,
    /// With the integrated model: density of the wind rate's random walk (N/s per
    /// sqrt(s)), finite and > 0. Default 0.02.
    pub wind_rate_noise: f64,
    /// With the integrated model: initial standard deviation of the wind rate (N/s),
    /// finite and > 0. Default 0.5.
    pub initial_wind_rate_sigma: f64,
    /// Initial state estimate `x0[12]` (the measured components are replaced by the
    /// first measurement when ANDI primes the filter). Default zeros (at rest at the
    /// origin); finite.
    pub x0: [f64; 12],
}

impl QuadrsUkfSettings {
    /// The C view of Rust settings and an initial estimate.
    pub fn from_rust(s: &WindUkfSettings, x0: &State) -> Self {
        let (wind_rate_noise, initial_wind_rate_sigma) = match s.wind_model {
            WindModel::IntegratedRandomWalk {
                rate_noise,
                initial_rate_sigma,
            } => (rate_noise, initial_rate_sigma),
            WindModel::RandomWalk => match WindModel::INTEGRATED_DEFAULT {
                WindModel::IntegratedRandomWalk {
                    rate_noise,
                    initial_rate_sigma,
                } => (rate_noise, initial_rate_sigma),
                WindModel::RandomWalk => (0.0, 0.0),
            },
        };
        Self {
            struct_size: core::mem::size_of::<Self>(),
            dt: s.dt,
            substeps: s.substeps,
            measurement: match s.measurement {
                MeasurementSet::Full => QuadrsMeasurement::Full as c_int,
                MeasurementSet::Report => QuadrsMeasurement::Report as c_int,
            },
            process_noise: s.process_noise.into(),
            initial_sigma: s.initial_sigma.into(),
            sensor_noise: QuadrsSensorNoise {
                position: s.sensor_noise.position,
                velocity: s.sensor_noise.velocity,
                angle: s.sensor_noise.angle,
                rate: s.sensor_noise.rate,
            },
            wind_model: match s.wind_model {
                WindModel::RandomWalk => QuadrsWindModel::RandomWalk as c_int,
                WindModel::IntegratedRandomWalk { .. } => QuadrsWindModel::Integrated as c_int,
            },
            wind_rate_noise,
            initial_wind_rate_sigma,
            x0: (*x0).into(),
        }
    }

    /// The Rust settings (every other field at its Rust default) and the initial estimate.
    pub fn to_rust(&self) -> Result<(WindUkfSettings, State), CtrlError> {
        let measurement = match self.measurement {
            0 => MeasurementSet::Full,
            1 => MeasurementSet::Report,
            _ => {
                return Err(CtrlError::InvalidSetting {
                    name: "measurement",
                    reason: "must be QUADRS_MEASUREMENT_FULL (0) or QUADRS_MEASUREMENT_REPORT (1)",
                })
            }
        };
        if !self.x0.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::InvalidSetting {
                name: "x0",
                reason: "must be finite",
            });
        }
        let wind_model = match self.wind_model {
            0 => WindModel::RandomWalk,
            1 => WindModel::IntegratedRandomWalk {
                rate_noise: self.wind_rate_noise,
                initial_rate_sigma: self.initial_wind_rate_sigma,
            },
            _ => return Err(CtrlError::InvalidSetting {
                name: "wind_model",
                reason:
                    "must be QUADRS_WIND_MODEL_RANDOM_WALK (0) or QUADRS_WIND_MODEL_INTEGRATED (1)",
            }),
        };
        let n = self.sensor_noise;
        Ok((
            WindUkfSettings {
                measurement,
                dt: self.dt,
                substeps: self.substeps,
                process_noise: self.process_noise.into(),
                initial_sigma: self.initial_sigma.into(),
                sensor_noise: SensorNoise {
                    position: n.position,
                    velocity: n.velocity,
                    angle: n.angle,
                    rate: n.rate,
                },
                wind_model,
                ..WindUkfSettings::default()
            },
            State::from(self.x0),
        ))
    }
}

/// The wind UKF (opaque). Build with [`quadrs_ukf_new`], free with [`quadrs_ukf_free`].
pub struct QuadrsUkf(Handle<WindUkf>);
opaque!(QuadrsUkf, WindUkf);

/// Write the Rust defaults of the wind UKF (`WindUkfSettings::default()`: the report's
/// 15-state model; `x0` zeros) to `*out`; NULL is a no-op.
///
/// # Safety
/// `out` is NULL or valid for writing one `QuadrsUkfSettings`.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_settings_default(out: *mut QuadrsUkfSettings) {
    if !out.is_null() {
        let s = QuadrsUkfSettings::from_rust(&WindUkfSettings::default(), &State::zeros());
        // SAFETY: non-NULL and writable (caller's contract).
        unsafe { out.write_unaligned(s) };
    }
}

/// Build the filter for the model `p` at `s->x0` with zero wind and the initial
/// covariance. `*out` is the object, or NULL on any error. Each control period: first
/// [`quadrs_ukf_predict`] with the thrusts applied over it, then [`quadrs_ukf_update`]
/// with the new measurement (at the first instant only the update).
///
/// # Safety
/// `p`, `s` NULL or readable (`s->struct_size` set); `out` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_new(
    p: *const QuadrsParams,
    s: *const QuadrsUkfSettings,
    out: *mut *mut QuadrsUkf,
) -> c_int {
    guard(|| {
        // SAFETY: pointer contracts of this function.
        unsafe { clear_out(out, "out") }?;
        let model = unsafe { read_model(p) }?;
        let s = unsafe { read_settings(s, "s") }?;
        let (settings, x0) = s.to_rust().map_err(Fail::setup)?;
        if settings.wind_model != WindModel::RandomWalk {
            return Err(Fail::setup(CtrlError::InvalidSetting {
                name: "wind_model",
                reason: "the standalone filter has the 15-state model \
                         (QUADRS_WIND_MODEL_RANDOM_WALK); ANDI takes both",
            }));
        }
        let ukf = WindUkf::new(model, settings, x0).map_err(Fail::setup)?;
        // SAFETY: `out` checked non-NULL above.
        unsafe { publish(out, ukf) };
        Ok(QuadrsCode::Ok)
    })
}

/// Time update over `dt` with the rotor thrusts `u[4]` (N) held. Errors (filter
/// unchanged): NULL, non-finite `u`, a numerical failure (a sigma point at the
/// Euler singularity).
///
/// # Safety
/// `f` NULL or a live object from [`quadrs_ukf_new`]; `u` NULL or 4 doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_predict(f: *mut QuadrsUkf, u: *const f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(f, "f", |ukf| {
            let u = Input::from(read_finite::<4>(u, "u")?);
            ukf.predict(&u).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Measurement update with `y[12]` in state layout (m, m/s, rad, rad/s); only the
/// components of the measurement set are read and must be finite (the others may hold
/// anything, NaN included). Errors (filter unchanged): NULL, non-finite measured
/// component, numerical failure.
///
/// # Safety
/// `f` NULL or a live object from [`quadrs_ukf_new`]; `y` NULL or 12 doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_update(f: *mut QuadrsUkf, y: *const f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(f, "f", |ukf| {
            let y = State::from(read_array::<12>(y, "y")?);
            let measured = ukf.settings().measurement.indices();
            if !measured.iter().all(|&i| y[i].is_finite()) {
                return Err(Fail::new(
                    QuadrsCode::ErrNonFinite,
                    "`y` holds NaN or infinity in a measured component",
                ));
            }
            ukf.update(&y).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// The estimate: state `x[12]` and wind force `wind[3]` (N, inertial).
///
/// # Safety
/// `f` NULL or a live object from [`quadrs_ukf_new`]; `x` NULL or 12 writable doubles,
/// `wind` NULL or 3 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_state(
    f: *const QuadrsUkf,
    x: *mut f64,
    wind: *mut f64,
) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle_ref(f, "f", |ukf| {
            let x = out_ptr(x, "x")?;
            let wind = out_ptr(wind, "wind")?;
            write_array(x, &ukf.state().into());
            write_array(wind, &ukf.wind().into());
            Ok(QuadrsCode::Ok)
        })
    }
}

/// The covariance of the augmented state `[x (12); F (3)]`, `p[225]` (15 x 15,
/// symmetric; row-major and column-major agree).
///
/// # Safety
/// `f` NULL or a live object from [`quadrs_ukf_new`]; `p` NULL or 225 writable doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_covariance(f: *const QuadrsUkf, p: *mut f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle_ref(f, "f", |ukf| {
            let p = out_ptr(p, "p")?;
            let c = ukf.covariance();
            let mut v = [0.0; 225];
            v.copy_from_slice(c.as_slice());
            write_array(p, &v);
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Restart at `x0[12]` with zero wind and the initial covariance.
///
/// # Safety
/// `f` NULL or a live object from [`quadrs_ukf_new`]; `x0` NULL or 12 doubles.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_reset(f: *mut QuadrsUkf, x0: *const f64) -> c_int {
    // SAFETY: pointer contracts of this function.
    unsafe {
        with_handle(f, "f", |ukf| {
            let x0 = State::from(read_finite::<12>(x0, "x0")?);
            ukf.reset(&x0).map_err(Fail::run)?;
            Ok(QuadrsCode::Ok)
        })
    }
}

/// Free the filter; NULL is a no-op.
///
/// # Safety
/// `f` NULL or an object from [`quadrs_ukf_new`] not freed before and not in use.
#[no_mangle]
pub unsafe extern "C" fn quadrs_ukf_free(f: *mut QuadrsUkf) {
    // SAFETY: pointer contract of this function.
    unsafe { free_handle(f) }
}
