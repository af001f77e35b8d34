//! What the estimators measure and how noisy it is: the measurement sets of the wind
//! filter and the sensor-noise sigmas (the same sigmas drive the simulated sensors of
//! [`crate::sim`] and the measurement covariance `R` of [`super::WindUkf`]).

use crate::error::CtrlError;
use quad_dyn::State;

/// Which state components the estimator measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum MeasurementSet {
    /// The report's eq. 6.16: velocity and Euler rates (6). Leaves position, yaw and
    /// the tilt/wind split unobservable (see the module documentation).
    Report,
    /// Position, velocity, Euler angles and Euler rates (12). Fully observable with
    /// the wind; the default.
    #[default]
    Full,
}

pub(crate) const REPORT_IDX: [usize; 6] = [3, 4, 5, 9, 10, 11];
pub(crate) const FULL_IDX: [usize; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];

impl MeasurementSet {
    /// Every set, for iteration.
    pub const ALL: [Self; 2] = [Self::Report, Self::Full];

    /// Indices into [`State`] of the measured components, in measurement order.
    pub fn indices(&self) -> &'static [usize] {
        match self {
            Self::Report => &REPORT_IDX,
            Self::Full => &FULL_IDX,
        }
    }

    /// Number of measured components.
    pub fn dim(&self) -> usize {
        self.indices().len()
    }

    /// Name (`"report"`, `"full"`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Report => "report",
            Self::Full => "full",
        }
    }

    /// Parse `"report" | "full"`.
    pub fn from_name(name: &str) -> Result<Self, CtrlError> {
        match name {
            "report" => Ok(Self::Report),
            "full" => Ok(Self::Full),
            _ => Err(CtrlError::InvalidSetting {
                name: "measurement",
                reason: "must be one of report, full",
            }),
        }
    }
}

/// Standard deviations of the sensor noise, per state block.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    /// Position (m). Default 0.02.
    pub position: f64,
    /// Velocity (m/s). Default 0.05.
    pub velocity: f64,
    /// Euler angles (rad). Default 0.005.
    pub angle: f64,
    /// Euler rates (rad/s). Default 0.02.
    pub rate: f64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self {
            position: 0.02,
            velocity: 0.05,
            angle: 0.005,
            rate: 0.02,
        }
    }
}

impl SensorNoise {
    /// No noise at all.
    pub fn zero() -> Self {
        Self {
            position: 0.0,
            velocity: 0.0,
            angle: 0.0,
            rate: 0.0,
        }
    }

    /// Sigma of each of the 12 state components.
    pub fn sigmas(&self) -> State {
        let mut s = State::zeros();
        for i in 0..3 {
            s[i] = self.position;
            s[3 + i] = self.velocity;
            s[6 + i] = self.angle;
            s[9 + i] = self.rate;
        }
        s
    }

    /// Check every sigma finite and >= 0.
    pub fn validate(&self) -> Result<(), CtrlError> {
        if self.sigmas().iter().all(|v| v.is_finite() && *v >= 0.0) {
            Ok(())
        } else {
            Err(CtrlError::InvalidSetting {
                name: "sensor_noise",
                reason: "every sigma must be finite and >= 0",
            })
        }
    }
}
