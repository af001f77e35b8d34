//! Scenario S1 and every default of a closed-loop run, in one place.
//!
//! | setting | S1 default |
//! |---|---|
//! | reference | figure-8, A = 20 m, w = 2 pi / 20 rad/s, tau = 10 s, yaw 0 (report eq. 3.1-3.3, ramp as a factor) |
//! | initial state | at rest at the origin |
//! | duration | 100 s |
//! | plant step | 1 ms, RK4, input and wind held over the step |
//! | control rate | 50 Hz, zero-order hold |
//! | wind | `F_x = 5 sin(2 pi t / 50)` N (report eq. 5.15) |
//! | seed | 0 (sensor noise, random wind, force noise) |
//! | sensor noise sigma | position 0.02 m, velocity 0.05 m/s, angles 0.005 rad, Euler rates 0.02 rad/s |
//! | vertical-speed requirement | `|vz| <= 1.5` m/s (report eq. 4.27): the MPC's bound by default, and what the metrics judge |
//! | start time | 0 s (the reference and the gust start at `t0`) |
//! | rotor lag | none (`motor_tau = 0`, the report's model) |
//! | supervision | on ([`super::monitor`]: the run ends when the vehicle is lost) |
//! | actuator limits | rotor speed 0.25x..1.75x hover (thrust 0.0625x..3.0625x hover), report eq. 4.29 |
//! | parameters | report Table 3.1 |
//!
//! LQR, MPC and NDI use the true state, as in the report; ANDI sees only the noisy
//! measurements ([`crate::Observation`]).

use super::monitor::MonitorSettings;
use crate::error::CtrlError;
use crate::estimation::SensorNoise;
use nalgebra::Vector3;
use quad_dyn::{
    AnyReference, BandLimited, Disturbance, Figure8, Params, RotorLimits, State, WindProfile,
    DEFAULT_PLANT_DT,
};

/// Distance from the origin (m) beyond which a run counts as diverged and stops. A start
/// or a reference point beyond it is refused by [`Scenario::validate`]: a run could not
/// leave it, and its squared errors would overflow the metrics.
pub const DIVERGENCE_RADIUS: f64 = 1e4;

/// Which disturbance acts on the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindSpec {
    /// No external force.
    None,
    /// The report's gust `F_x = 5 sin(2 pi t / 50)` N (S1).
    Sine,
    /// Seeded smooth band-limited random force, RMS `rms` N per axis, cutoff `cutoff_hz`.
    Band {
        /// RMS force per axis (N).
        rms: Vector3<f64>,
        /// Highest frequency (Hz).
        cutoff_hz: f64,
    },
    /// White Gaussian force noise of standard deviation `sigma` N per axis, a new sample
    /// every plant step (the report's ultimate-bound disturbance).
    Noise {
        /// Standard deviation per axis (N).
        sigma: f64,
    },
    /// The report's gust plus white Gaussian force noise.
    SineNoise {
        /// Standard deviation per axis (N).
        sigma: f64,
    },
}

impl WindSpec {
    /// Default band-limited wind: RMS (1.5, 1.5, 0.5) N, cutoff 0.2 Hz.
    pub fn default_band() -> Self {
        Self::Band {
            rms: Vector3::new(1.5, 1.5, 0.5),
            cutoff_hz: 0.2,
        }
    }

    /// Default noise level for `"noise"`: sigma 0.05 N (the top of the report's sweep).
    pub fn default_noise() -> Self {
        Self::Noise { sigma: 0.05 }
    }

    /// Parse `"none" | "sine" | "band" | "noise"` with default levels.
    pub fn from_name(name: &str) -> Result<Self, CtrlError> {
        match name {
            "none" => Ok(Self::None),
            "sine" => Ok(Self::Sine),
            "band" => Ok(Self::default_band()),
            "noise" => Ok(Self::default_noise()),
            _ => Err(CtrlError::InvalidSetting {
                name: "wind",
                reason: "must be one of none, sine, band, noise",
            }),
        }
    }

    /// Build the plant disturbance for a seed.
    pub fn build(&self, seed: u64) -> Result<Disturbance, CtrlError> {
        Ok(match *self {
            Self::None => Disturbance::none(),
            Self::Sine => Disturbance::report_gust(),
            Self::Band { rms, cutoff_hz } => Disturbance::from_profile(WindProfile::Band(
                BandLimited::new(rms, cutoff_hz, seed)?,
            )),
            Self::Noise { sigma } => Disturbance::none().with_noise(sigma, seed)?,
            Self::SineNoise { sigma } => Disturbance::report_gust().with_noise(sigma, seed)?,
        })
    }
}

/// A closed-loop run: plant, reference, disturbance, sensors and timing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// Plant parameters. Default: Table 3.1.
    pub params: Params,
    /// Actuator limits applied by the plant. Default: 0.25x..1.75x hover speed.
    pub limits: RotorLimits,
    /// Reference. Default: the report's figure-8.
    pub reference: AnyReference,
    /// Disturbance. Default: the report's sine gust.
    pub wind: WindSpec,
    /// Sensor noise. Default: [`SensorNoise::default`].
    pub sensor_noise: SensorNoise,
    /// Initial state. Default: at rest at the origin.
    pub x0: State,
    /// Simulated time (s). Default 100.
    pub duration: f64,
    /// Plant RK4 step (s). Default 1e-3.
    pub plant_dt: f64,
    /// Controller rate (Hz). Default 50. `1 / (control_rate * plant_dt)` must be an integer.
    pub control_rate: f64,
    /// Seed of every random source. Default 0.
    pub seed: u64,
    /// Vertical-speed requirement `|vz| <= vz_limit` (m/s, report eq. 4.27). Default 1.5.
    /// The MPC built for this scenario bounds vz by it ([`crate::factory`]), and
    /// [`super::Metrics::vz_violation`] is measured against it.
    pub vz_limit: f64,
    /// Start time (s): the run covers `[t0, t0 + duration)` of the reference and the
    /// wind, so a start can meet the gust at any phase and the figure-8 anywhere on its
    /// path. Default 0. Finite and >= 0.
    pub t0: f64,
    /// First-order rotor lag `tau f' = f_cmd - f` (s), 0 for none (the report's model).
    /// Default 0. Finite and >= 0; the rotors start at the first command.
    pub motor_tau: f64,
    /// Supervision thresholds. Default: [`MonitorSettings::default`].
    pub monitor: MonitorSettings,
}

impl Default for Scenario {
    fn default() -> Self {
        Self::s1()
    }
}

impl Scenario {
    /// Scenario S1: the report's figure-8 in wind (see the module table).
    pub fn s1() -> Self {
        Self {
            params: Params::default(),
            limits: RotorLimits::default(),
            reference: AnyReference::Figure8(Figure8::default()),
            wind: WindSpec::Sine,
            sensor_noise: SensorNoise::default(),
            x0: State::zeros(),
            duration: 100.0,
            plant_dt: DEFAULT_PLANT_DT,
            control_rate: 50.0,
            seed: 0,
            vz_limit: 1.5,
            t0: 0.0,
            motor_tau: 0.0,
            monitor: MonitorSettings::default(),
        }
    }

    /// Control period (s).
    pub fn control_dt(&self) -> f64 {
        1.0 / self.control_rate
    }

    /// Plant steps per control step, checking that it is a positive integer.
    pub fn substeps(&self) -> Result<usize, CtrlError> {
        let r = 1.0 / (self.control_rate * self.plant_dt);
        let n = r.round();
        if !(r.is_finite() && n >= 1.0 && (r - n).abs() < 1e-9 * n) {
            return Err(CtrlError::InvalidSetting {
                name: "control_rate",
                reason: "the control period must be a whole number of plant steps",
            });
        }
        Ok(n as usize)
    }

    /// Number of control steps in the run.
    pub fn control_steps(&self) -> usize {
        (self.duration * self.control_rate).round() as usize
    }

    /// Check every setting.
    pub fn validate(&self) -> Result<(), CtrlError> {
        self.params.validate()?;
        self.limits.validate()?;
        self.sensor_noise.validate()?;
        let pos = |name, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(CtrlError::InvalidSetting {
                    name,
                    reason: "must be finite and > 0",
                })
            }
        };
        pos("duration", self.duration)?;
        pos("plant_dt", self.plant_dt)?;
        pos("control_rate", self.control_rate)?;
        pos("vz_limit", self.vz_limit)?;
        for (name, v) in [("t0", self.t0), ("motor_tau", self.motor_tau)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CtrlError::InvalidSetting {
                    name,
                    reason: "must be finite and >= 0 (s)",
                });
            }
        }
        self.monitor.validate()?;
        if !self.x0.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::InvalidSetting {
                name: "x0",
                reason: "must be finite",
            });
        }
        if self.x0.fixed_rows::<3>(0).norm() > DIVERGENCE_RADIUS {
            return Err(CtrlError::InvalidSetting {
                name: "x0",
                reason: "its position is beyond the 10 km divergence radius",
            });
        }
        if quad_dyn::Reference::sample(&self.reference, 0.0).pos.norm() > DIVERGENCE_RADIUS {
            return Err(CtrlError::InvalidSetting {
                name: "reference",
                reason: "its position is beyond the 10 km divergence radius",
            });
        }
        if self.control_steps() == 0 {
            return Err(CtrlError::InvalidSetting {
                name: "duration",
                reason: "shorter than one control period",
            });
        }
        self.substeps()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_dyn::Hover;

    #[test]
    fn a_start_or_reference_beyond_the_divergence_radius_is_refused() {
        let mut s = Scenario::s1();
        s.x0[0] = DIVERGENCE_RADIUS * 0.999;
        assert!(s.validate().is_ok());
        s.x0[0] = DIVERGENCE_RADIUS * 1.001;
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("x0"), "{e}");
        let mut s = Scenario::s1();
        let far = Vector3::new(0.0, DIVERGENCE_RADIUS * 1.001, 0.0);
        s.reference = AnyReference::Hover(Hover::new(far, 0.0).unwrap());
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("reference"), "{e}");
    }
}
