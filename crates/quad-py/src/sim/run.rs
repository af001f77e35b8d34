//! One closed-loop run: its spec ([`RunSpec`]), [`run`] (no GIL needed) and
//! `quadrs.simulate`.

use super::limits::check_log_size;
use super::options::make_spec;
use super::result::PySimResult;
use crate::convert::arg;
use crate::errors::factory_error;
use crate::interrupt::interruptible;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::factory::{build, FactoryError, Options, Setup};
use quad_ctrl::sim::{simulate_with, Cancel, Scenario, SimResult};
use quad_dyn::Params;

/// One closed-loop run, fully specified, without any Python object.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Controller name (see [`quad_ctrl::factory::CONTROLLERS`]).
    pub controller: String,
    /// Controller options (consumed by the factory).
    pub options: Options,
    /// Plant, reference, wind, sensors and timing.
    pub scenario: Scenario,
    /// The controller's model parameters if they differ from the plant's.
    pub controller_params: Option<Params>,
}

/// Build the controller and run the closed loop (no GIL needed), stopping when
/// `cancel` is raised.
pub fn run(spec: &RunSpec, cancel: &Cancel) -> Result<SimResult, FactoryError> {
    cancel.check()?;
    let mut setup = Setup::from_scenario(&spec.scenario);
    if let Some(p) = spec.controller_params {
        setup.params = p;
    }
    let mut ctrl = build(&spec.controller, &setup, spec.options.clone())?;
    Ok(simulate_with(ctrl.as_mut(), &spec.scenario, cancel)?)
}

/// Run `controller` on scenario S1 (or a variant of it) and return the log.
///
/// See the `.pyi` stub for the options. The run happens on a worker thread with the
/// GIL released; Ctrl-C stops it (`KeyboardInterrupt`).
#[pyfunction]
#[pyo3(signature = (controller, duration=100.0, wind="sine", seed=0, control_rate=50.0, **options))]
pub fn simulate(
    py: Python<'_>,
    controller: &str,
    #[pyo3(from_py_with = arg::duration)] duration: f64,
    wind: &str,
    #[pyo3(from_py_with = arg::seed)] seed: i128,
    #[pyo3(from_py_with = arg::control_rate)] control_rate: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PySimResult> {
    let spec = make_spec(controller, duration, wind, seed, control_rate, options)?;
    check_log_size(&spec)?;
    let name = spec.controller.clone();
    let r = interruptible(py, move |cancel| run(&spec, cancel))?.map_err(factory_error)?;
    Ok(PySimResult::new(py, &name, r))
}
