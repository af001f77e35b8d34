//! `quadrs.envelope`: the flight-envelope study (`quad_ctrl::studies::envelope`) and the
//! `EnvelopeResult` it returns. Runs on rayon threads with the GIL released; Ctrl-C stops
//! it ([`crate::interrupt`]).

use crate::convert::{arg, rows_to_py, slice_to_py, vector};
use crate::errors::{factory_error, size_error, value_error};
use crate::interrupt::interruptible;
use crate::sim::{options_from_dict, workers_arg, workers_py};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use quad_ctrl::studies::envelope::{envelope, EnvelopeResult, EnvelopeSettings, MAX_STARTS};
use quad_dyn::{AnyReference, Hover, Reference};

/// Result of `quadrs.envelope`: one entry per start (random starts first, then the named
/// corners), plus the rates per kind of start.
#[pyclass(name = "EnvelopeResult", module = "quadrs._quadrs", frozen)]
pub struct PyEnvelopeResult {
    /// Controller name.
    #[pyo3(get)]
    controller: String,
    /// Kind of each start: "random" or a corner ("far_with_gust", "far_against_gust",
    /// "below", "above_falling", "climbing", "tumbling", "tumbling_mixed", "yawed").
    #[pyo3(get)]
    kind: Vec<&'static str>,
    /// Start time of each start (n,), s.
    #[pyo3(get)]
    t0: Py<PyArray1<f64>>,
    /// Initial state of each start (n, 12).
    #[pyo3(get)]
    x0: Py<PyArray2<f64>>,
    /// Position offset of each start from the reference at t0 (n, 3), m.
    #[pyo3(get)]
    offset: Py<PyArray2<f64>>,
    /// Whether each start was recovered (n,).
    #[pyo3(get)]
    recovered: Py<PyArray1<bool>>,
    /// Whether each start was excluded by the stated rule (n,).
    #[pyo3(get)]
    excluded: Py<PyArray1<bool>>,
    /// Why each start was not recovered (None if it was): "flipped",
    /// "lost:REASON" (the supervision's reason), "not_converged", "tilt_exceeded",
    /// "nominal_lost".
    #[pyo3(get)]
    failure: Vec<Option<String>>,
    /// Time after t0 from which the position stays within the tolerance of the nominal
    /// run (s), None if the start was not recovered.
    #[pyo3(get)]
    recovery_time: Vec<Option<f64>>,
    /// Largest tilt over each run (n,), rad.
    #[pyo3(get)]
    peak_tilt: Py<PyArray1<f64>>,
    /// Largest tilt after the first second (n,), rad.
    #[pyo3(get)]
    late_tilt: Py<PyArray1<f64>>,
    /// Largest distance to the nominal run over the last window (n,), m.
    #[pyo3(get)]
    final_error: Py<PyArray1<f64>>,
    inner: EnvelopeResult,
}

impl PyEnvelopeResult {
    fn new(py: Python<'_>, r: EnvelopeResult, reference: &AnyReference) -> Self {
        let o = &r.outcomes;
        let offsets: Vec<nalgebra::Vector3<f64>> = o
            .iter()
            .map(|x| x.start.x0.fixed_rows::<3>(0) - reference.sample(x.start.t0).pos)
            .collect();
        let col = |f: &dyn Fn(&quad_ctrl::studies::Outcome) -> f64| -> Vec<f64> {
            o.iter().map(f).collect()
        };
        Self {
            controller: r.controller.clone(),
            kind: o.iter().map(|x| x.start.kind.as_str()).collect(),
            t0: slice_to_py(py, &col(&|x| x.start.t0)).unbind(),
            x0: rows_to_py(py, &o.iter().map(|x| x.start.x0).collect::<Vec<_>>()).unbind(),
            offset: rows_to_py(py, &offsets).unbind(),
            recovered: PyArray1::from_vec(py, o.iter().map(|x| x.recovered).collect()).unbind(),
            excluded: PyArray1::from_vec(py, o.iter().map(|x| x.excluded).collect()).unbind(),
            failure: o.iter().map(|x| x.failure.map(|f| f.name())).collect(),
            recovery_time: o.iter().map(|x| x.recovery_time).collect(),
            peak_tilt: slice_to_py(py, &col(&|x| x.peak_tilt)).unbind(),
            late_tilt: slice_to_py(py, &col(&|x| x.late_tilt)).unbind(),
            final_error: slice_to_py(py, &col(&|x| x.final_error)).unbind(),
            inner: r,
        }
    }
}

#[pymethods]
impl PyEnvelopeResult {
    /// Recovered share of the starts that were not excluded.
    #[getter]
    fn rate(&self) -> f64 {
        self.inner.rate()
    }

    /// Per kind of start: {kind: {"starts", "excluded", "recovered", "rate"}}.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for k in self.inner.summary() {
            let e = PyDict::new(py);
            e.set_item("starts", k.starts)?;
            e.set_item("excluded", k.excluded)?;
            e.set_item("recovered", k.recovered)?;
            e.set_item("rate", k.rate())?;
            d.set_item(k.kind.as_str(), e)?;
        }
        Ok(d)
    }

    fn __len__(&self) -> usize {
        self.inner.outcomes.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "EnvelopeResult(controller='{}', starts={}, recovered={:.1} %)",
            self.controller,
            self.inner.outcomes.len(),
            100.0 * self.inner.rate()
        )
    }
}

fn reference_of(v: Option<&Bound<'_, PyAny>>) -> PyResult<AnyReference> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(EnvelopeSettings::default().reference);
    };
    if let Ok(name) = v.extract::<String>() {
        return match name.as_str() {
            "hover" => Ok(EnvelopeSettings::default().reference),
            "figure8" => Ok(AnyReference::default()),
            other => Err(value_error(format!(
                "unknown reference '{other}': expected 'hover' (at (0, 0, 10) m), 'figure8' \
                 or a hover point (x, y, z)"
            ))),
        };
    }
    let p = vector::<3>("reference", v)?;
    Ok(AnyReference::Hover(
        Hover::new(p, 0.0).map_err(crate::errors::dyn_error)?,
    ))
}

/// The flight-envelope study (docs/envelope.md): `starts` seeded random starts across the
/// envelope (position offset in the 10 m ball, velocity in the 5 m/s ball, roll and pitch
/// within +-0.6 rad, Euler rates within +-3 rad/s, any yaw, t0 in [0, 100) s, S1's gust)
/// plus the named corners, each flown for `duration` s and judged against the same
/// controller's nominal run. `reference`: "hover" (at (0, 0, 10) m, default), "figure8"
/// or a hover point (3,). Every other keyword is a controller option, as in `simulate`.
/// Runs on `workers` threads (default: one per core) with the GIL released; Ctrl-C stops it.
#[pyfunction]
#[pyo3(name = "envelope", signature = (controller, reference=None, starts=1000, corners=true, seed=0,
    duration=25.0, motor_tau=0.0, workers=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn envelope_py(
    py: Python<'_>,
    controller: &str,
    reference: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = arg::starts)] starts: i128,
    corners: bool,
    #[pyo3(from_py_with = arg::seed)] seed: i128,
    #[pyo3(from_py_with = arg::duration)] duration: f64,
    #[pyo3(from_py_with = arg::motor_tau)] motor_tau: f64,
    #[pyo3(from_py_with = workers_py)] workers: Option<i64>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyEnvelopeResult> {
    if starts < 0 {
        return Err(value_error(format!(
            "`starts` must be an integer >= 0, got {starts}"
        )));
    }
    if starts > MAX_STARTS as i128 {
        return Err(size_error(format!(
            "`starts` = {starts} is over the limit of {MAX_STARTS} starts per study"
        )));
    }
    let s = EnvelopeSettings {
        reference: reference_of(reference)?,
        starts: starts as usize,
        corners,
        seed: u64::try_from(seed).map_err(|_| {
            value_error(format!(
                "`seed` must be an integer in [0, 2^64), got {seed}"
            ))
        })?,
        duration,
        motor_tau,
        options: options_from_dict(options)?,
        ..EnvelopeSettings::default()
    };
    s.validate().map_err(crate::errors::ctrl_error)?;
    if duration > 3600.0 {
        return Err(size_error(format!(
            "`duration` = {duration} s per start is over the limit of 3600 s"
        )));
    }
    let workers = workers_arg(workers)?;
    let name = controller.to_string();
    let reference = s.reference;
    let r = interruptible(py, move |cancel| envelope(&name, &s, workers, cancel))?
        .map_err(factory_error)?;
    Ok(PyEnvelopeResult::new(py, r, &reference))
}
