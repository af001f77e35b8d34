//! `quadrs.simulate`, `quadrs.simulate_many` and the `SimResult` they return.
//!
//! Python arguments are parsed into a pure-Rust [`RunSpec`] first; the run itself
//! (controller construction and the whole closed loop) happens on a worker thread with
//! the GIL released ([`crate::interrupt::interruptible`]: Ctrl-C stops it), and, for
//! `simulate_many`, on rayon worker threads.

use crate::convert::{arg, positive, rows_to_py, scalar, slice_to_py, vector};
use crate::errors::{factory_error, size_error, value_error};
use crate::interrupt::{interruptible, interruptible_counted};
use crate::params::PyParams;
use crate::pickle;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyBaseException, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use quad_ctrl::control::mpc::MAX_HORIZON;
use quad_ctrl::estimation::SensorNoise;
use quad_ctrl::factory::{
    build, ControllerKind, ControllerSpec, FactoryError, OptValue, Options, Setup,
};
use quad_ctrl::sim::log::{SimLog, MAX_LOG_BYTES};
use quad_ctrl::sim::{simulate_with, Cancel, Loss, Metrics, Scenario, SimResult, WindSpec};
use quad_dyn::{AnyReference, Hover, Params, NX};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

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

/// Memory a run takes besides its log (bytes): its spec, the Rust result and the
/// `SimResult` with its ten numpy arrays. Measured: 100 000 one-step runs of
/// `simulate_many` took 510 MB of resident memory, about 5 kB a run; 8 kB keeps a margin.
pub const RUN_OVERHEAD_BYTES: u128 = 8 << 10;

/// Bytes of memory a run takes: the Rust log, its numpy copy and the fixed
/// [`RUN_OVERHEAD_BYTES`].
pub fn run_bytes(spec: &RunSpec) -> u128 {
    2 * SimLog::bytes_for(spec.scenario.control_steps() as u128) + RUN_OVERHEAD_BYTES
}

/// Largest total memory of one `simulate_many` call (bytes): 8 GiB (Rust logs, their
/// numpy copies and the per-run overhead, [`run_bytes`]).
pub const MAX_SWEEP_BYTES: u128 = 8 << 30;

/// Memory of an MPC controller per horizon step (bytes), an upper bound: measured
/// (maximum resident set after construction and one step) 30 kB a step at N = 1000 to
/// 10 000 and 95 kB at N = 320, the largest horizon with the fast path's dense Schur
/// table.
pub const MPC_BYTES_PER_HORIZON_STEP: u128 = 100 << 10;

/// Memory of the controller a run builds (bytes): an MPC's grows with its horizon
/// ([`MPC_BYTES_PER_HORIZON_STEP`]); the other controllers' is fixed and small (in
/// [`RUN_OVERHEAD_BYTES`]). Options the factory refuses count 0 (the run reports them).
pub fn controller_bytes(spec: &RunSpec) -> u128 {
    let setup = Setup::from_scenario(&spec.scenario);
    let parsed = ControllerKind::from_name(&spec.controller)
        .and_then(|k| ControllerSpec::parse(k, &setup, spec.options.clone()));
    match parsed {
        Ok(ControllerSpec::Mpc(s)) => {
            MPC_BYTES_PER_HORIZON_STEP * s.horizon.min(MAX_HORIZON) as u128
        }
        _ => 0,
    }
}

/// Rows of `save_csv` written between two signal checks (about 12 MB).
const CSV_ROWS_PER_CHUNK: usize = 20_000;

/// Configurations parsed between two signal checks of `simulate_many` (parsing a
/// million of them takes seconds).
const CONFIGS_PER_SIGNAL_CHECK: usize = 1000;

/// Largest `workers` of `simulate_many`.
pub const MAX_WORKERS: i64 = 256;

/// Largest number of configurations of one `simulate_many` call.
pub const MAX_RUNS: usize = 1_000_000;

/// Convert a Python option value.
fn opt_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<OptValue> {
    if v.is_instance_of::<PyBool>() {
        return Ok(OptValue::Bool(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(OptValue::Int)
            .map_err(|_| value_error(format!("option `{key}` is out of range")));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(OptValue::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(OptValue::Str(v.extract()?));
    }
    if let Ok(x) = v.extract::<f64>() {
        // numpy scalars and other objects with __float__
        return Ok(OptValue::Float(x));
    }
    let np = v.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (v, "float64"))
        .and_then(|a| a.call_method0("ravel"))
        .and_then(|a| a.extract::<Vec<f64>>())
        .map_err(|_| value_error(format!("option `{key}` has an unsupported type")))?;
    Ok(OptValue::Floats(arr))
}

fn sensor_noise(v: &Bound<'_, PyAny>) -> PyResult<SensorNoise> {
    if v.is_none() {
        return Ok(SensorNoise::zero());
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(if v.extract::<bool>()? {
            SensorNoise::default()
        } else {
            SensorNoise::zero()
        });
    }
    let d = v.cast::<PyDict>().map_err(|_| {
        value_error("`sensor_noise` must be None, a bool or a dict with keys position, velocity, angle, rate")
    })?;
    let mut n = SensorNoise::default();
    for (k, val) in d.iter() {
        let k: String = k.extract()?;
        let x: f64 = val
            .extract()
            .map_err(|_| value_error(format!("`sensor_noise['{k}']` must be a number")))?;
        match k.as_str() {
            "position" => n.position = x,
            "velocity" => n.velocity = x,
            "angle" => n.angle = x,
            "rate" => n.rate = x,
            _ => {
                return Err(value_error(format!(
                "`sensor_noise` has unknown key '{k}' (expected position, velocity, angle, rate)"
            )))
            }
        }
    }
    n.validate()
        .map_err(|_| value_error("`sensor_noise`: every sigma must be finite and >= 0"))?;
    Ok(n)
}

/// `"figure8"` (the report's, default) or a hover point `(x, y, z)` (m).
pub fn reference_arg(v: &Bound<'_, PyAny>) -> PyResult<AnyReference> {
    if let Ok(name) = v.extract::<String>() {
        if name == "figure8" {
            Ok(AnyReference::default())
        } else {
            Err(value_error(format!(
                "unknown reference '{name}': expected 'figure8' or a hover point (x, y, z)"
            )))
        }
    } else {
        let p = vector::<3>("reference", v)?;
        Ok(AnyReference::Hover(
            Hover::new(p, 0.0).map_err(crate::errors::dyn_error)?,
        ))
    }
}

/// Convert a dict of keyword arguments into controller [`Options`].
pub fn options_from_dict(d: Option<&Bound<'_, PyDict>>) -> PyResult<Options> {
    let mut o = Options::new();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            let val = opt_value(&key, &v)?;
            o.insert(key, val);
        }
    }
    Ok(o)
}

fn params_arg(key: &str, v: &Bound<'_, PyAny>) -> PyResult<Params> {
    v.cast::<PyParams>()
        .map(|p| p.borrow().inner)
        .map_err(|_| value_error(format!("`{key}` must be a quadrs.Params")))
}

fn nonneg(key: &str, v: f64) -> PyResult<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(value_error(format!(
            "`{key}` must be finite and >= 0 (s), got {v}"
        )))
    }
}

/// A number given as a keyword option or a config entry: any failure is a `ConfigError`
/// naming `key` (out of range included).
fn float_arg(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    scalar::<f64>(key, v).map_err(|e| {
        if e.is_instance_of::<PyTypeError>(v.py()) {
            value_error(format!("`{key}` must be a number"))
        } else {
            e
        }
    })
}

/// Parse the arguments of `simulate` into a [`RunSpec`]. Scenario keywords are taken
/// out of `options`; everything else goes to the controller factory.
pub fn make_spec(
    controller: &str,
    duration: f64,
    wind: &str,
    seed: i128,
    control_rate: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<RunSpec> {
    let mut s = Scenario::s1();
    s.duration = positive("duration", duration)?;
    s.control_rate = positive("control_rate", control_rate)?;
    s.seed = u64::try_from(seed).map_err(|_| {
        value_error(format!(
            "`seed` must be an integer in [0, 2^64), got {seed}"
        ))
    })?;
    s.wind = WindSpec::from_name(wind).map_err(|_| {
        value_error(format!(
            "unknown wind '{wind}': expected one of none, sine, band, noise"
        ))
    })?;
    let mut opts = Options::new();
    let mut controller_params = None;
    let mut noise_sigma: Option<f64> = None;
    let mut band_rms: Option<Vector3<f64>> = None;
    let mut band_cutoff: Option<f64> = None;
    if let Some(d) = options {
        for (k, v) in d.iter() {
            let key: String = k.extract()?;
            match key.as_str() {
                "params" => s.params = params_arg("params", &v)?,
                "controller_params" => {
                    controller_params = Some(params_arg("controller_params", &v)?)
                }
                "x0" => s.x0 = vector::<NX>("x0", &v)?,
                "plant_dt" => s.plant_dt = positive("plant_dt", float_arg("plant_dt", &v)?)?,
                "t0" => s.t0 = nonneg("t0", float_arg("t0", &v)?)?,
                "monitor" => {
                    s.monitor.enabled = v
                        .extract::<bool>()
                        .map_err(|_| value_error("`monitor` must be a bool"))?
                }
                "motor_tau" => s.motor_tau = nonneg("motor_tau", float_arg("motor_tau", &v)?)?,
                "sensor_noise" => s.sensor_noise = sensor_noise(&v)?,
                "reference" => s.reference = reference_arg(&v)?,
                "noise_sigma" => {
                    let x = float_arg("noise_sigma", &v)?;
                    if !(x.is_finite() && x >= 0.0) {
                        return Err(value_error(format!(
                            "`noise_sigma` must be finite and >= 0, got {x}"
                        )));
                    }
                    noise_sigma = Some(x);
                }
                "band_rms" => band_rms = Some(vector::<3>("band_rms", &v)?),
                "band_cutoff" => {
                    band_cutoff = Some(positive("band_cutoff", float_arg("band_cutoff", &v)?)?)
                }
                _ => opts.insert(key.clone(), opt_value(&key, &v)?),
            }
        }
    }
    if let Some(sigma) = noise_sigma {
        s.wind = match s.wind {
            WindSpec::None | WindSpec::Noise { .. } => WindSpec::Noise { sigma },
            WindSpec::Sine | WindSpec::SineNoise { .. } => WindSpec::SineNoise { sigma },
            WindSpec::Band { .. } => {
                return Err(value_error(
                    "`noise_sigma` applies to wind 'none', 'sine' or 'noise', not 'band'",
                ))
            }
        };
    }
    if band_rms.is_some() || band_cutoff.is_some() {
        match (&mut s.wind, WindSpec::default_band()) {
            (WindSpec::Band { rms, cutoff_hz }, WindSpec::Band { .. }) => {
                if let Some(r) = band_rms {
                    *rms = r;
                }
                if let Some(c) = band_cutoff {
                    *cutoff_hz = c;
                }
            }
            _ => {
                return Err(value_error(
                    "`band_rms` / `band_cutoff` apply only to wind 'band'",
                ))
            }
        }
    }
    s.validate().map_err(crate::errors::ctrl_error)?;
    if let Some(p) = controller_params {
        p.validate().map_err(crate::errors::dyn_error)?;
    }
    Ok(RunSpec {
        controller: controller.to_string(),
        options: opts,
        scenario: s,
        controller_params,
    })
}

/// Result of a closed-loop run: one row per control step (50 Hz by default).
#[pyclass(name = "SimResult", module = "quadrs._quadrs", frozen)]
pub struct PySimResult {
    /// Controller name.
    #[pyo3(get)]
    controller: String,
    /// Time of each control instant (s), shape (n,).
    #[pyo3(get)]
    t: Py<PyArray1<f64>>,
    /// True state (n, 12).
    #[pyo3(get)]
    x: Py<PyArray2<f64>>,
    /// Reference state (n, 12): position, velocity, yaw; other entries 0.
    #[pyo3(get)]
    x_ref: Py<PyArray2<f64>>,
    /// Rotor thrusts produced over each control period (n, 4), N: the commanded ones
    /// (`u_cmd`) through the rotor lag (`motor_tau`; equal to `u_cmd` without lag).
    #[pyo3(get)]
    u: Py<PyArray2<f64>>,
    /// Rotor thrusts commanded after the actuator limits (n, 4), N.
    #[pyo3(get)]
    u_cmd: Py<PyArray2<f64>>,
    /// Rotor speeds of `u` (n, 4), rpm.
    #[pyo3(get)]
    rpm: Py<PyArray2<f64>>,
    /// True wind force (n, 3), N, inertial, without its white-noise part.
    #[pyo3(get)]
    wind: Py<PyArray2<f64>>,
    /// The controller's wind estimate (n, 3), N, or None.
    #[pyo3(get)]
    wind_est: Option<Py<PyArray2<f64>>>,
    /// Whether a rotor command was clamped (n,).
    #[pyo3(get)]
    saturated: Py<PyArray1<bool>>,
    /// Controller compute time per control step (n,), s.
    #[pyo3(get)]
    compute_time: Py<PyArray1<f64>>,
    /// Per-axis mean-square position error (3,), m^2.
    #[pyo3(get)]
    mse: Py<PyArray1<f64>>,
    inner: SimResult,
}

impl PySimResult {
    /// Wrap a Rust result (copies the log into numpy arrays once).
    pub fn new(py: Python<'_>, controller: &str, r: SimResult) -> Self {
        let log = &r.log;
        Self {
            controller: controller.to_string(),
            t: slice_to_py(py, &log.t).unbind(),
            x: rows_to_py(py, &log.x).unbind(),
            x_ref: rows_to_py(py, &log.x_ref).unbind(),
            u: rows_to_py(py, &log.u).unbind(),
            u_cmd: rows_to_py(py, &log.u_cmd).unbind(),
            rpm: rows_to_py(py, &log.rpm).unbind(),
            wind: rows_to_py(py, &log.wind).unbind(),
            wind_est: log.wind_est.as_ref().map(|w| rows_to_py(py, w).unbind()),
            saturated: PyArray1::from_slice(py, &log.saturated).unbind(),
            compute_time: slice_to_py(py, &log.compute_time).unbind(),
            mse: PyArray1::from_slice(py, r.metrics.mse.as_slice()).unbind(),
            inner: r,
        }
    }

    fn arrays<'py>(&self, py: Python<'py>) -> Vec<(&'static str, Option<Bound<'py, PyAny>>)> {
        vec![
            ("t", Some(self.t.bind(py).clone().into_any())),
            ("x", Some(self.x.bind(py).clone().into_any())),
            ("x_ref", Some(self.x_ref.bind(py).clone().into_any())),
            ("u", Some(self.u.bind(py).clone().into_any())),
            ("u_cmd", Some(self.u_cmd.bind(py).clone().into_any())),
            ("rpm", Some(self.rpm.bind(py).clone().into_any())),
            ("wind", Some(self.wind.bind(py).clone().into_any())),
            (
                "wind_est",
                self.wind_est
                    .as_ref()
                    .map(|w| w.bind(py).clone().into_any()),
            ),
            (
                "saturated",
                Some(self.saturated.bind(py).clone().into_any()),
            ),
            (
                "compute_time",
                Some(self.compute_time.bind(py).clone().into_any()),
            ),
            ("mse", Some(self.mse.bind(py).clone().into_any())),
        ]
    }
}

#[pymethods]
impl PySimResult {
    /// Summary metrics: mse, rms, max_error (m^2 / m per axis), saturation_time (s),
    /// vz_violation, max_abs_vz (m/s), control_effort (N^2 s), rpm_min, rpm_max (rpm),
    /// wind_est_rms (N, None if not estimated), compute_median, compute_max (s),
    /// controller_errors, fallbacks, diverged.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let m = &self.inner.metrics;
        let d = PyDict::new(py);
        d.set_item("mse", m.mse.as_slice().to_vec())?;
        d.set_item("rms", m.rms.as_slice().to_vec())?;
        d.set_item("max_error", m.max_error.as_slice().to_vec())?;
        d.set_item("saturation_time", m.saturation_time)?;
        d.set_item("vz_violation", m.vz_violation)?;
        d.set_item("max_abs_vz", m.max_abs_vz)?;
        d.set_item("control_effort", m.control_effort)?;
        d.set_item("rpm_min", m.rpm_range.0)?;
        d.set_item("rpm_max", m.rpm_range.1)?;
        d.set_item("wind_est_rms", m.wind_est_rms)?;
        d.set_item("compute_median", m.compute_median)?;
        d.set_item("compute_max", m.compute_max)?;
        d.set_item("controller_errors", self.inner.controller_errors)?;
        d.set_item("fallbacks", self.inner.fallbacks)?;
        d.set_item("diverged", self.inner.diverged)?;
        d.set_item("lost", self.lost())?;
        Ok(d)
    }

    /// True if the run stopped early because the vehicle was lost (see `lost`).
    #[getter]
    fn diverged(&self) -> bool {
        self.inner.diverged
    }

    /// Why and when the supervision ended the run, or None: `(reason, t)` with reason
    /// one of "non_finite", "singular", "tilt", "rate", "position_error", "diverging"
    /// and `t` (s) the control instant of the detection.
    #[getter]
    fn lost(&self) -> Option<(&'static str, f64)> {
        self.inner.lost.map(|l| (l.reason.as_str(), l.t))
    }

    /// Every array (same objects as the attributes) plus `controller` and `metrics`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("controller", &self.controller)?;
        for (k, v) in self.arrays(py) {
            d.set_item(k, v)?;
        }
        d.set_item("metrics", self.metrics(py)?)?;
        Ok(d)
    }

    /// Save every array to a `.npz` file (numpy.savez); `wind_est` is left out when
    /// None, scalar metrics are stored as `metric_<name>` (None ones left out). A path
    /// that cannot be written is an `OSError`.
    fn save_npz(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        check_path(&path)?;
        let kw = PyDict::new(py);
        for (k, v) in self.arrays(py) {
            if let Some(v) = v {
                kw.set_item(k, v)?;
            }
        }
        for (k, v) in self.metrics(py)?.iter() {
            if v.is_none() {
                continue;
            }
            let k: String = k.extract()?;
            if !matches!(k.as_str(), "mse") {
                kw.set_item(format!("metric_{k}"), v)?;
            }
        }
        kw.set_item("controller", &self.controller)?;
        py.import("numpy")?
            .call_method("savez", (path,), Some(&kw))?;
        Ok(())
    }

    /// Save the log as CSV, one row per control step: t, x0..x11, xref0..xref11,
    /// u1..u4 (N, produced), ucmd1..ucmd4 (N, commanded), rpm1..rpm4, wind_x..wind_z (N),
    /// [west_x..west_z (N)], saturated, compute_time (s). A path that cannot be written is
    /// an `OSError`.
    ///
    /// Written in chunks of [`CSV_ROWS_PER_CHUNK`] rows with the GIL released and signals
    /// checked in between: the memory stays small for any log (a whole 2 GiB log as one
    /// string would take 4 GB), and Ctrl-C stops it (the partial file is removed).
    fn save_csv(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        check_path(&path)?;
        let os_err = |e: std::io::Error| {
            pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
        };
        let mut w = std::io::BufWriter::new(std::fs::File::create(&path).map_err(os_err)?);
        let n = self.inner.log.t.len();
        let mut written = w.write_all(self.csv_header().as_bytes());
        let mut k = 0;
        while written.is_ok() && k < n {
            let end = (k + CSV_ROWS_PER_CHUNK).min(n);
            written = py.detach(|| self.write_csv_rows(&mut w, k..end));
            if let Err(e) = py.check_signals() {
                drop(w);
                let _ = std::fs::remove_file(&path);
                return Err(e);
            }
            k = end;
        }
        written.and_then(|()| w.flush()).map_err(os_err)
    }

    fn __len__(&self) -> usize {
        self.inner.log.t.len()
    }

    /// Pickle support ([`crate::pickle`]): the arrays as they are, the metrics and the
    /// outcome as plain values.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let arrays: Vec<Bound<'py, PyAny>> = me
            .arrays(py)
            .into_iter()
            .filter(|(k, _)| *k != "mse")
            .map(|(_, v)| v.unwrap_or_else(|| py.None().into_bound(py)))
            .collect();
        let m = &me.inner.metrics;
        let metrics = (
            m.mse.as_slice().to_vec(),
            m.rms.as_slice().to_vec(),
            m.max_error.as_slice().to_vec(),
            m.saturation_time,
            m.vz_violation,
            m.max_abs_vz,
            m.control_effort,
            m.rpm_range,
            m.wind_est_rms,
            m.compute_median,
            m.compute_max,
        );
        let outcome = (
            me.inner.controller_errors,
            me.inner.fallbacks,
            me.inner.diverged,
            me.lost(),
        );
        let state = (
            pickle::FORMAT,
            &me.controller,
            PyTuple::new(py, arrays)?,
            metrics,
            outcome,
        )
            .into_pyobject(py)?;
        pickle::reduce(slf.as_any(), state)
    }

    /// Rebuild a result from the state of `__reduce__` (used by pickle).
    #[classmethod]
    fn _from_state(
        _cls: &Bound<'_, pyo3::types::PyType>,
        py: Python<'_>,
        state: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Self::from_state(py, state)
    }

    fn __repr__(&self) -> String {
        let m = self.inner.metrics.mse;
        format!(
            "SimResult(controller='{}', steps={}, mse=[{:.4e}, {:.4e}, {:.4e}], diverged={})",
            self.controller,
            self.inner.log.t.len(),
            m[0],
            m[1],
            m[2],
            if self.inner.diverged { "True" } else { "False" }
        )
    }
}

/// A path with a NUL byte is a `ConfigError` (the OS cannot represent it).
fn check_path(path: &std::path::Path) -> PyResult<()> {
    if path.as_os_str().as_encoded_bytes().contains(&0) {
        return Err(value_error(format!(
            "`path` contains a NUL byte: {:?}",
            path.display().to_string()
        )));
    }
    Ok(())
}

impl PySimResult {
    fn from_state(py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<Self> {
        const C: &str = "SimResult";
        let p = pickle::parts(C, state, 4)?;
        let controller: String = pickle::get(C, "controller", &p[0])?;
        let a = pickle::parts_of(C, "arrays", &p[1], 10)?;
        let log = SimLog {
            t: pickle::f64s(C, "t", &a[0])?,
            x: pickle::f64_rows(C, "x", &a[1])?,
            x_ref: pickle::f64_rows(C, "x_ref", &a[2])?,
            u: pickle::f64_rows(C, "u", &a[3])?,
            u_cmd: pickle::f64_rows(C, "u_cmd", &a[4])?,
            rpm: pickle::f64_rows(C, "rpm", &a[5])?,
            wind: pickle::f64_rows(C, "wind", &a[6])?,
            wind_est: if a[7].is_none() {
                None
            } else {
                Some(pickle::f64_rows(C, "wind_est", &a[7])?)
            },
            saturated: pickle::bools(C, "saturated", &a[8])?,
            compute_time: pickle::f64s(C, "compute_time", &a[9])?,
        };
        let n = log.t.len();
        pickle::same_length(
            C,
            n,
            &[
                ("x", log.x.len()),
                ("x_ref", log.x_ref.len()),
                ("u", log.u.len()),
                ("u_cmd", log.u_cmd.len()),
                ("rpm", log.rpm.len()),
                ("wind", log.wind.len()),
                ("wind_est", log.wind_est.as_ref().map_or(n, Vec::len)),
                ("saturated", log.saturated.len()),
                ("compute_time", log.compute_time.len()),
            ],
        )?;
        type MetricsState = (
            [f64; 3],
            [f64; 3],
            [f64; 3],
            f64,
            f64,
            f64,
            f64,
            (f64, f64),
            Option<f64>,
            f64,
            f64,
        );
        let m: MetricsState = pickle::get(C, "metrics", &p[2])?;
        let metrics = Metrics {
            mse: Vector3::from(m.0),
            rms: Vector3::from(m.1),
            max_error: Vector3::from(m.2),
            saturation_time: m.3,
            vz_violation: m.4,
            max_abs_vz: m.5,
            control_effort: m.6,
            rpm_range: m.7,
            wind_est_rms: m.8,
            compute_median: m.9,
            compute_max: m.10,
        };
        let (controller_errors, fallbacks, diverged, lost): (
            u64,
            u64,
            bool,
            Option<(String, f64)>,
        ) = pickle::get(C, "outcome", &p[3])?;
        let lost = match lost {
            None => None,
            Some((reason, t)) => Some(Loss {
                reason: pickle::loss_reason(C, &reason)?,
                t,
            }),
        };
        let r = SimResult {
            log,
            metrics,
            controller_errors,
            fallbacks,
            diverged,
            lost,
        };
        Ok(Self::new(py, &controller, r))
    }

    /// The CSV header line (with its newline).
    fn csv_header(&self) -> String {
        let mut head: Vec<String> = vec!["t".into()];
        head.extend((0..NX).map(|i| format!("x{i}")));
        head.extend((0..NX).map(|i| format!("xref{i}")));
        head.extend((1..=4).map(|i| format!("u{i}")));
        head.extend((1..=4).map(|i| format!("ucmd{i}")));
        head.extend((1..=4).map(|i| format!("rpm{i}")));
        head.extend(["wind_x", "wind_y", "wind_z"].map(String::from));
        if self.inner.log.wind_est.is_some() {
            head.extend(["west_x", "west_y", "west_z"].map(String::from));
        }
        head.extend(["saturated", "compute_time"].map(String::from));
        head.join(",") + "\n"
    }

    /// Write the CSV rows `rows` of the log.
    fn write_csv_rows(
        &self,
        w: &mut impl std::io::Write,
        rows: std::ops::Range<usize>,
    ) -> std::io::Result<()> {
        let log = &self.inner.log;
        let mut line = String::with_capacity(800);
        for k in rows {
            line.clear();
            let _ = write!(line, "{:e}", log.t[k]);
            let mut push = |v: &[f64]| {
                for x in v {
                    let _ = write!(line, ",{x:e}");
                }
            };
            push(log.x[k].as_slice());
            push(log.x_ref[k].as_slice());
            push(log.u[k].as_slice());
            push(log.u_cmd[k].as_slice());
            push(log.rpm[k].as_slice());
            push(log.wind[k].as_slice());
            if let Some(wind_est) = &log.wind_est {
                push(wind_est[k].as_slice());
            }
            let _ = writeln!(
                line,
                ",{},{:e}",
                u8::from(log.saturated[k]),
                log.compute_time[k]
            );
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }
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

/// A run's log over [`MAX_LOG_BYTES`] is refused before anything runs.
fn check_log_size(spec: &RunSpec) -> PyResult<()> {
    let steps = spec.scenario.control_steps() as u128;
    let bytes = SimLog::bytes_for(steps);
    if bytes > MAX_LOG_BYTES {
        return Err(size_error(format!(
            "`duration` x `control_rate` = {steps} logged steps would need {bytes} bytes, \
             over the limit of {MAX_LOG_BYTES} bytes per run"
        )));
    }
    Ok(())
}

/// Re-raise `e` with `ctx` in front of its message, keeping its type.
fn with_context(py: Python<'_>, e: PyErr, ctx: &str) -> PyErr {
    let msg = format!("{ctx}: {}", e.value(py));
    match e.get_type(py).call1((msg,)) {
        Ok(v) => PyErr::from_value(v),
        Err(_) => e,
    }
}

fn spec_from_config(item: &Bound<'_, PyAny>) -> PyResult<RunSpec> {
    let d = item
        .cast::<PyDict>()
        .map_err(|_| value_error("must be a dict of simulate() keyword arguments"))?
        .copy()?;
    let take = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        let v = d.get_item(k)?;
        if v.is_some() {
            d.del_item(k)?;
        }
        Ok(v)
    };
    let controller: String = match take("controller")? {
        Some(v) => v
            .extract()
            .map_err(|_| value_error("`controller` must be a str"))?,
        None => return Err(value_error("missing key 'controller'")),
    };
    let duration = match take("duration")? {
        Some(v) => float_arg("duration", &v)?,
        None => 100.0,
    };
    let wind: String = match take("wind")? {
        Some(v) => v
            .extract()
            .map_err(|_| value_error("`wind` must be a str"))?,
        None => "sine".into(),
    };
    let seed: i128 = match take("seed")? {
        Some(v) => scalar::<i128>("seed", &v).map_err(|e| {
            if e.is_instance_of::<PyTypeError>(v.py()) {
                value_error("`seed` must be an integer")
            } else {
                e
            }
        })?,
        None => 0,
    };
    let control_rate = match take("control_rate")? {
        Some(v) => float_arg("control_rate", &v)?,
        None => 50.0,
    };
    make_spec(&controller, duration, &wind, seed, control_rate, Some(&d))
}

/// What a sweep does with a configuration that fails (`errors=`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Errors {
    /// Raise the failure of the first failing configuration (by index), after every run
    /// has finished (the default).
    Raise,
    /// Return each failure (the exception object) in the place of its result.
    Return,
}

/// The `errors` argument: "raise" or "return".
pub fn errors_arg(v: &str) -> PyResult<Errors> {
    match v {
        "raise" => Ok(Errors::Raise),
        "return" => Ok(Errors::Return),
        other => Err(value_error(format!(
            "`errors` must be 'raise' or 'return', got {other:?}"
        ))),
    }
}

/// The `batch_size` argument (items per task of a sweep on a Dask cluster): `None`, or
/// an int >= 1 (any larger than the sweep makes one task). Below 1, or an int beyond
/// 2^127, is a `ConfigError`.
pub fn batch_size_py(obj: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    if obj.is_none() {
        return Ok(None);
    }
    let n = scalar::<i128>("batch_size", obj)?;
    if n < 1 {
        return Err(value_error(format!(
            "`batch_size` must be an int >= 1 (items per task), got {n}"
        )));
    }
    Ok(Some(usize::try_from(n).unwrap_or(usize::MAX)))
}

/// The helper module of sweeps on a cluster and of progress bars (`quadrs._sweep`).
pub fn sweep_module(py: Python<'_>) -> PyResult<Bound<'_, PyModule>> {
    py.import("quadrs._sweep")
}

/// The client of `client=`: `None` for a local run; otherwise checked to be a
/// `dask.distributed.Client` (an `ImportError` saying how to install Dask when it is
/// missing, a `TypeError` for anything else).
pub fn client_arg<'a, 'py>(
    client: Option<&'a Bound<'py, PyAny>>,
) -> PyResult<Option<&'a Bound<'py, PyAny>>> {
    match client.filter(|c| !c.is_none()) {
        None => Ok(None),
        Some(c) => {
            sweep_module(c.py())?.call_method1("check_client", (c,))?;
            Ok(Some(c))
        }
    }
}

/// Run `work` interruptibly ([`interruptible_counted`]) with a progress bar of `total`
/// items when `progress` asks for one (`quadrs._sweep.progress_bar`: `None` = when stderr
/// is a terminal; nothing, and no error, without tqdm), updated every 50 ms.
pub fn with_progress<T: Send + 'static>(
    py: Python<'_>,
    progress: Option<bool>,
    total: usize,
    desc: &str,
    work: impl FnOnce(&Cancel, &AtomicUsize) -> T + Send + 'static,
) -> PyResult<T> {
    let bar = sweep_module(py)?.call_method1("progress_bar", (total, progress, desc))?;
    if bar.is_none() {
        return interruptible_counted(py, work, |_| Ok(()));
    }
    let r = interruptible_counted(py, work, |done| {
        bar.call_method1("update_to", (done,)).map(|_| ())
    });
    let closed = bar.call_method0("close");
    let r = r?;
    closed?;
    Ok(r)
}

/// Parse the configurations of `simulate_many`, checking their count against
/// [`MAX_RUNS`] and the total log memory of the valid ones against [`MAX_SWEEP_BYTES`]
/// as they come (both always raise). A configuration that does not parse raises with
/// `errors=Raise` and is returned in its place with `Return`. The items come back too
/// (a sweep on a cluster sends them).
#[allow(clippy::type_complexity)]
pub fn parse_configs<'py>(
    py: Python<'py>,
    configs: &Bound<'py, PyAny>,
    mode: Errors,
) -> PyResult<(Vec<PyResult<RunSpec>>, Vec<Bound<'py, PyAny>>)> {
    let mut specs = Vec::new();
    let mut items = Vec::new();
    let mut bytes: u128 = 0;
    for (i, item) in configs
        .try_iter()
        .map_err(|_| value_error("`configs` must be a list of dicts"))?
        .enumerate()
    {
        if i % CONFIGS_PER_SIGNAL_CHECK == CONFIGS_PER_SIGNAL_CHECK - 1 {
            py.check_signals()?;
        }
        if i >= MAX_RUNS {
            return Err(size_error(format!(
                "`configs` holds more than {MAX_RUNS} configurations (the limit per call)"
            )));
        }
        let item = item?;
        let spec = spec_from_config(&item)
            .and_then(|spec| check_log_size(&spec).map(|()| spec))
            .map_err(|e| with_context(py, e, &format!("configs[{i}]")));
        match spec {
            Ok(spec) => {
                bytes = bytes.saturating_add(run_bytes(&spec));
                if bytes > MAX_SWEEP_BYTES {
                    return Err(size_error(format!(
                        "`configs`: the first {} runs would need {bytes} bytes, over the limit \
                         of {MAX_SWEEP_BYTES} bytes per call (logs, their numpy copies and \
                         {RUN_OVERHEAD_BYTES} bytes a run)",
                        i + 1
                    )));
                }
                specs.push(Ok(spec));
            }
            Err(e) if mode == Errors::Raise => return Err(e),
            Err(e) => specs.push(Err(e)),
        }
        items.push(item);
    }
    Ok((specs, items))
}

/// Parse the configurations of `simulate_many` ([`parse_configs`]), raising on the first
/// one that does not parse.
pub fn specs_from_configs(py: Python<'_>, configs: &Bound<'_, PyAny>) -> PyResult<Vec<RunSpec>> {
    parse_configs(py, configs, Errors::Raise)?
        .0
        .into_iter()
        .collect()
}

/// The controllers alive at once (one per worker thread) with the logs of every run
/// must fit in [`MAX_SWEEP_BYTES`] (an MPC at a long horizon takes up to a gigabyte).
fn check_controller_memory(specs: &[RunSpec], workers: Option<usize>) -> PyResult<()> {
    let threads = workers
        .unwrap_or_else(rayon::current_num_threads)
        .min(specs.len()) as u128;
    let largest = specs.iter().map(controller_bytes).max().unwrap_or(0);
    let logs: u128 = specs.iter().map(run_bytes).sum();
    let bytes = logs.saturating_add(threads * largest);
    if bytes > MAX_SWEEP_BYTES {
        return Err(size_error(format!(
            "`configs` with `workers` = {threads}: {threads} controllers of up to {largest} \
             bytes alive at once (an MPC takes {MPC_BYTES_PER_HORIZON_STEP} bytes per horizon \
             step) and the runs' logs would need {bytes} bytes in all, over the limit of \
             {MAX_SWEEP_BYTES} bytes per call; use fewer workers or shorter horizons"
        )));
    }
    Ok(())
}

/// Check `workers` (`None`: one per core): below 1 is a `ConfigError`, above
/// [`MAX_WORKERS`] a `SizeLimitError`, both naming the cap.
pub fn workers_arg(workers: Option<i64>) -> PyResult<Option<usize>> {
    match workers {
        None => Ok(None),
        Some(w) if (1..=MAX_WORKERS).contains(&w) => Ok(Some(w as usize)),
        Some(w) if w > MAX_WORKERS => Err(size_error(format!(
            "`workers` must be in 1..={MAX_WORKERS} (the cap on threads per call), got {w}"
        ))),
        Some(w) => Err(value_error(format!(
            "`workers` must be in 1..={MAX_WORKERS} (the cap on threads per call), got {w}"
        ))),
    }
}

/// The `workers` argument: an int too large even for `i64` is over the cap as well
/// (`SizeLimitError`), not an `OverflowError`.
pub fn workers_py(obj: &Bound<'_, PyAny>) -> PyResult<Option<i64>> {
    if obj.is_instance_of::<PyInt>() && obj.gt(MAX_WORKERS)? {
        return Err(size_error(format!(
            "`workers` must be in 1..={MAX_WORKERS} (the cap on threads per call), got {}",
            scalar::<i128>("workers", obj)
                .map(|w| w.to_string())
                .unwrap_or_else(|_| "an int beyond 2^127".into())
        )));
    }
    arg::workers(obj)
}

/// Run every spec on a rayon pool of `workers` threads (default: one per core), in order,
/// counting the finished runs in `done`; once `cancel` is raised the remaining runs return
/// `Interrupted` at once.
pub fn run_all(
    specs: &[RunSpec],
    workers: Option<usize>,
    cancel: &Cancel,
    done: &AtomicUsize,
) -> Result<Vec<Result<SimResult, FactoryError>>, String> {
    use rayon::prelude::*;
    let work = || {
        specs
            .par_iter()
            .map(|s| {
                let r = run(s, cancel);
                done.fetch_add(1, Ordering::Relaxed);
                r
            })
            .collect::<Vec<_>>()
    };
    match workers {
        None => Ok(work()),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|pool| pool.install(work))
            .map_err(|e| e.to_string()),
    }
}

/// Run many configurations (dicts of `simulate` keyword arguments, including
/// `controller`) in parallel on `workers` threads (default: one per core, at most
/// [`MAX_WORKERS`]), GIL released, or with `client` (a `dask.distributed.Client`) as
/// tasks of `batch_size` configurations on its workers, `workers` threads each. Results
/// are in order and identical to one-by-one `simulate` calls (except the measured compute
/// times), wherever they ran. A configuration that fails raises its error naming its index
/// (`errors="raise"`, after every run), or comes back as the exception object in its
/// place (`errors="return"`). `progress`: a bar on stderr (None: when it is a terminal).
/// Ctrl-C cancels the remaining runs (or tasks).
#[pyfunction]
#[pyo3(signature = (configs, workers=None, *, client=None, progress=None, errors="raise", batch_size=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_many(
    py: Python<'_>,
    configs: &Bound<'_, PyAny>,
    #[pyo3(from_py_with = workers_py)] workers: Option<i64>,
    client: Option<&Bound<'_, PyAny>>,
    progress: Option<bool>,
    errors: &str,
    #[pyo3(from_py_with = batch_size_py)] batch_size: Option<usize>,
) -> PyResult<Vec<Py<PyAny>>> {
    let workers = workers_arg(workers)?;
    let mode = errors_arg(errors)?;
    let client = client_arg(client)?;
    let (parsed, items) = parse_configs(py, configs, mode)?;
    let n = parsed.len();
    let mut out: Vec<Option<PyResult<Py<PyAny>>>> = Vec::with_capacity(n);
    let mut index = Vec::with_capacity(n);
    let mut specs = Vec::with_capacity(n);
    for (i, p) in parsed.into_iter().enumerate() {
        match p {
            Ok(spec) => {
                index.push(i);
                specs.push(spec);
                out.push(None);
            }
            Err(e) => out.push(Some(Err(e))),
        }
    }
    if let Some(client) = client {
        let sent = PyList::new(py, index.iter().map(|&i| &items[i]))?;
        let got = sweep_module(py)?.call_method1(
            "simulate_many_on",
            (client, sent, index.clone(), workers, progress, batch_size),
        )?;
        let got: Vec<Bound<'_, PyAny>> = got.extract()?;
        if got.len() != index.len() {
            return Err(crate::errors::internal_error(format!(
                "internal error in quadrs: the cluster returned {} results for {} runs",
                got.len(),
                index.len()
            )));
        }
        for (&i, r) in index.iter().zip(got) {
            out[i] = Some(if r.is_instance_of::<PyBaseException>() {
                Err(PyErr::from_value(r))
            } else {
                Ok(r.unbind())
            });
        }
    } else {
        check_controller_memory(&specs, workers)?;
        let names: Vec<String> = specs.iter().map(|s| s.controller.clone()).collect();
        let results = with_progress(py, progress, specs.len(), "simulate_many", move |c, d| {
            run_all(&specs, workers, c, d)
        })?
        .map_err(|e| crate::errors::internal_error(format!("cannot start worker threads: {e}")))?;
        for (k, (r, name)) in results.into_iter().zip(&names).enumerate() {
            if k % CONFIGS_PER_SIGNAL_CHECK == CONFIGS_PER_SIGNAL_CHECK - 1 {
                py.check_signals()?;
            }
            let i = index[k];
            out[i] = Some(match r {
                Ok(r) => Ok(Py::new(py, PySimResult::new(py, name, r))?.into_any()),
                Err(e) => Err(with_context(py, factory_error(e), &format!("configs[{i}]"))),
            });
        }
    }
    finish(py, out, mode)
}

/// The results of a sweep under `mode`: with `Raise`, the error of the first failing
/// item (a note counts the others); with `Return`, every error as its exception object in
/// its place.
fn finish(
    py: Python<'_>,
    out: Vec<Option<PyResult<Py<PyAny>>>>,
    mode: Errors,
) -> PyResult<Vec<Py<PyAny>>> {
    let mut results = Vec::with_capacity(out.len());
    let mut first = None;
    let mut failed = 0usize;
    for r in out {
        let r = r.unwrap_or_else(|| {
            Err(crate::errors::internal_error(
                "internal error in quadrs: a run has no result",
            ))
        });
        match (r, mode) {
            (Ok(v), _) => results.push(v),
            (Err(e), Errors::Return) => results.push(e.into_value(py).into_any()),
            (Err(e), Errors::Raise) => {
                failed += 1;
                first.get_or_insert(e);
            }
        }
    }
    if let Some(e) = first {
        if failed > 1 {
            let v = e.value(py);
            if v.hasattr("add_note")? {
                v.call_method1(
                    "add_note",
                    (format!(
                        "{} more configuration{} failed; errors=\"return\" returns every \
                         result and failure in place",
                        failed - 1,
                        if failed == 2 { "" } else { "s" }
                    ),),
                )?;
            }
        }
        return Err(e);
    }
    Ok(results)
}
