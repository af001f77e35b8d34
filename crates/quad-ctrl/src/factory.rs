//! Build any controller by name, with scenario-consistent defaults.
//!
//! One place where the names `"lqr"`, `"ndi"`, `"andi"`, `"mpc"` map to types, used by
//! the figure-8 example and the Python bindings.

use crate::andi::{Andi, AndiSettings};
use crate::controller::Controller;
use crate::error::CtrlError;
use crate::estimation::{MeasurementSet, WindUkfSettings};
use crate::lqr::{Lqr, LqrSettings};
use crate::mpc::{Mpc, MpcSettings};
use crate::ndi::{Ndi, NdiSettings};
use crate::scenario::Scenario;
use quad_dyn::Quadrotor;

/// Names accepted by [`build`].
pub const CONTROLLERS: [&str; 4] = ["lqr", "ndi", "andi", "mpc"];

/// Options that are not part of the scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Control period (s); the scenario's control period by default.
    pub dt: f64,
    /// MPC horizon (steps). Default 50.
    pub horizon: usize,
    /// MPC vertical-speed constraint on (report Table 4.2) or off (Table 4.1). Default on.
    pub state_constraints: bool,
    /// ANDI's measurement set. Default [`MeasurementSet::Full`] (wind observable).
    pub measurement: MeasurementSet,
    /// MPC: certified fast path ahead of Clarabel. Default on.
    pub fast_path: bool,
    /// MPC: offset-free, with the UKF's force estimate in the prediction
    /// ([`MpcSettings::offset_free`]). Default off.
    pub offset_free: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            dt: 0.02,
            horizon: 50,
            state_constraints: true,
            measurement: MeasurementSet::Full,
            fast_path: true,
            offset_free: false,
        }
    }
}

/// Build the controller `name` for `scenario` (its reference, limits and rate).
pub fn build(
    name: &str,
    model: Quadrotor,
    scenario: &Scenario,
    opts: &Options,
) -> Result<Box<dyn Controller>, CtrlError> {
    match name {
        "lqr" => Ok(Box::new(Lqr::new(
            model,
            scenario.reference,
            LqrSettings {
                dt: opts.dt,
                limits: scenario.limits,
                ..LqrSettings::default()
            },
        )?)),
        "ndi" => Ok(Box::new(Ndi::new(
            model,
            scenario.reference,
            NdiSettings {
                dt: opts.dt,
                limits: scenario.limits,
                ..NdiSettings::default()
            },
        )?)),
        "andi" => {
            let ndi = NdiSettings {
                dt: opts.dt,
                limits: scenario.limits,
                ..NdiSettings::default()
            };
            let ukf = WindUkfSettings {
                dt: opts.dt,
                measurement: opts.measurement,
                // the filter's sensor model is the scenario's sensors
                sensor_noise: scenario.sensor_noise,
                ..WindUkfSettings::default()
            };
            Ok(Box::new(Andi::new(
                model,
                scenario.reference,
                AndiSettings {
                    ndi,
                    ukf,
                    x0: scenario.x0,
                    ..AndiSettings::default()
                },
            )?))
        }
        "mpc" => Ok(Box::new(Mpc::new(
            model,
            scenario.reference,
            MpcSettings {
                horizon: opts.horizon,
                dt: opts.dt,
                state_constraints: opts.state_constraints,
                limits: scenario.limits,
                fast_path: opts.fast_path,
                offset_free: opts.offset_free,
                ..MpcSettings::default()
            },
        )?)),
        _ => Err(CtrlError::InvalidSetting {
            name: "controller",
            reason: "must be one of lqr, ndi, andi, mpc",
        }),
    }
}
