//! `quadrs.envelope`: the flight-envelope study (`quad_ctrl::studies::envelope`) and the
//! `EnvelopeResult` it returns. Runs on rayon threads with the GIL released; Ctrl-C stops
//! it ([`crate::interrupt`]).

use crate::convert::{arg, rows_to_py, slice_to_py, vector};
use crate::errors::{factory_error, internal_error, size_error, value_error};
use crate::interrupt::interruptible;
use crate::pickle;
use crate::sim::{
    batch_size_py, client_arg, options_from_dict, sweep_module, with_progress, workers_arg,
    workers_py,
};
use crate::studies::check_parallel_logs;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};
use quad_ctrl::studies::envelope::{
    envelope_range, start_count, EnvelopeResult, EnvelopeSettings, Failure, Outcome, Start,
    StartKind, MAX_STARTS,
};
use quad_dyn::{AnyReference, Hover, Reference};
use std::sync::atomic::AtomicUsize;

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
        let offsets: Vec<nalgebra::Vector3<f64>> = r
            .outcomes
            .iter()
            .map(|x| x.start.x0.fixed_rows::<3>(0) - reference.sample(x.start.t0).pos)
            .collect();
        Self::from_parts(py, r, &offsets)
    }

    fn from_parts(py: Python<'_>, r: EnvelopeResult, offsets: &[nalgebra::Vector3<f64>]) -> Self {
        let o = &r.outcomes;
        let col = |f: &dyn Fn(&quad_ctrl::studies::Outcome) -> f64| -> Vec<f64> {
            o.iter().map(f).collect()
        };
        Self {
            controller: r.controller.clone(),
            kind: o.iter().map(|x| x.start.kind.as_str()).collect(),
            t0: slice_to_py(py, &col(&|x| x.start.t0)).unbind(),
            x0: rows_to_py(py, &o.iter().map(|x| x.start.x0).collect::<Vec<_>>()).unbind(),
            offset: rows_to_py(py, offsets).unbind(),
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

    /// The Rust result.
    pub fn inner(&self) -> &EnvelopeResult {
        &self.inner
    }

    fn from_state(py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<Self> {
        const C: &str = "EnvelopeResult";
        let p = pickle::parts(C, state, 12)?;
        let controller: String = pickle::get(C, "controller", &p[0])?;
        let kind: Vec<String> = pickle::get(C, "kind", &p[1])?;
        let t0 = pickle::f64s(C, "t0", &p[2])?;
        let x0 = pickle::f64_rows::<12>(C, "x0", &p[3])?;
        let offset = pickle::f64_rows::<3>(C, "offset", &p[4])?;
        let recovered = pickle::bools(C, "recovered", &p[5])?;
        let excluded = pickle::bools(C, "excluded", &p[6])?;
        let failure: Vec<Option<String>> = pickle::get(C, "failure", &p[7])?;
        let recovery_time: Vec<Option<f64>> = pickle::get(C, "recovery_time", &p[8])?;
        let peak_tilt = pickle::f64s(C, "peak_tilt", &p[9])?;
        let late_tilt = pickle::f64s(C, "late_tilt", &p[10])?;
        let final_error = pickle::f64s(C, "final_error", &p[11])?;
        let n = kind.len();
        pickle::same_length(
            C,
            n,
            &[
                ("t0", t0.len()),
                ("x0", x0.len()),
                ("offset", offset.len()),
                ("recovered", recovered.len()),
                ("excluded", excluded.len()),
                ("failure", failure.len()),
                ("recovery_time", recovery_time.len()),
                ("peak_tilt", peak_tilt.len()),
                ("late_tilt", late_tilt.len()),
                ("final_error", final_error.len()),
            ],
        )?;
        let mut outcomes = Vec::with_capacity(n);
        for i in 0..n {
            let kind = StartKind::ALL
                .into_iter()
                .find(|k| k.as_str() == kind[i])
                .ok_or_else(|| pickle::bad_state(C, format!("unknown kind '{}'", kind[i])))?;
            let failure = match &failure[i] {
                None => None,
                Some(f) => Some(failure_of(f)?),
            };
            outcomes.push(Outcome {
                start: Start {
                    kind,
                    t0: t0[i],
                    x0: x0[i],
                },
                excluded: excluded[i],
                recovered: recovered[i],
                failure,
                recovery_time: recovery_time[i],
                peak_tilt: peak_tilt[i],
                late_tilt: late_tilt[i],
                final_error: final_error[i],
            });
        }
        let r = EnvelopeResult {
            controller,
            outcomes,
        };
        Ok(Self::from_parts(py, r, &offset))
    }
}

/// The failure named `name` ([`Failure::name`]).
fn failure_of(name: &str) -> PyResult<Failure> {
    const C: &str = "EnvelopeResult";
    Ok(match name {
        "flipped" => Failure::Flipped,
        "not_converged" => Failure::NotConverged,
        "tilt_exceeded" => Failure::TiltExceeded,
        "nominal_lost" => Failure::NominalLost,
        other => match other.strip_prefix("lost:") {
            Some(reason) => Failure::Lost(pickle::loss_reason(C, reason)?),
            None => return Err(pickle::bad_state(C, format!("unknown failure '{other}'"))),
        },
    })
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

    /// Pickle support ([`crate::pickle`]): the arrays and lists as they are.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let me = slf.get();
        let parts: Vec<Bound<'py, PyAny>> = vec![
            pickle::FORMAT.into_pyobject(py)?.into_any(),
            me.controller.clone().into_pyobject(py)?.into_any(),
            me.kind.clone().into_pyobject(py)?.into_any(),
            me.t0.bind(py).clone().into_any(),
            me.x0.bind(py).clone().into_any(),
            me.offset.bind(py).clone().into_any(),
            me.recovered.bind(py).clone().into_any(),
            me.excluded.bind(py).clone().into_any(),
            me.failure.clone().into_pyobject(py)?.into_any(),
            me.recovery_time.clone().into_pyobject(py)?.into_any(),
            me.peak_tilt.bind(py).clone().into_any(),
            me.late_tilt.bind(py).clone().into_any(),
            me.final_error.bind(py).clone().into_any(),
        ];
        pickle::reduce(slf.as_any(), PyTuple::new(py, parts)?)
    }

    /// Rebuild a result from the state of `__reduce__` (used by pickle).
    #[classmethod]
    fn _from_state(
        _cls: &Bound<'_, PyType>,
        py: Python<'_>,
        state: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Self::from_state(py, state)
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

/// The settings of an `envelope` call (every check of its arguments).
#[allow(clippy::too_many_arguments)]
fn settings_of(
    reference: Option<&Bound<'_, PyAny>>,
    starts: i128,
    corners: bool,
    seed: i128,
    duration: f64,
    motor_tau: f64,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<EnvelopeSettings> {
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
    Ok(s)
}

/// Control steps of one flight of the study ([`EnvelopeSettings::scenario`]).
fn flight_steps(s: &EnvelopeSettings) -> u128 {
    let sc = quad_ctrl::sim::Scenario {
        duration: s.duration,
        ..quad_ctrl::sim::Scenario::s1()
    };
    sc.control_steps() as u128
}

/// The flight-envelope study (docs/envelope.md): `starts` seeded random starts across the
/// envelope (position offset in the 10 m ball, velocity in the 5 m/s ball, roll and pitch
/// within +-0.6 rad, Euler rates within +-3 rad/s, any yaw, t0 in [0, 100) s, S1's gust)
/// plus the named corners, each flown for `duration` s and judged against the same
/// controller's nominal run. `reference`: "hover" (at (0, 0, 10) m, default), "figure8"
/// or a hover point (3,). Every other keyword is a controller option, as in `simulate`.
/// Runs on `workers` threads (default: one per core) with the GIL released, or with
/// `client` (a `dask.distributed.Client`) as tasks of `batch_size` consecutive starts,
/// `workers` threads each; the result is the same bit for bit. `progress`: a bar on
/// stderr (None: when it is a terminal). Ctrl-C stops it.
#[pyfunction]
#[pyo3(name = "envelope", signature = (controller, reference=None, starts=1000, corners=true, seed=0,
    duration=25.0, motor_tau=0.0, workers=None, *, client=None, progress=None, batch_size=None,
    **options))]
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
    client: Option<&Bound<'_, PyAny>>,
    progress: Option<bool>,
    #[pyo3(from_py_with = batch_size_py)] batch_size: Option<usize>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyEnvelopeResult> {
    let s = settings_of(
        reference, starts, corners, seed, duration, motor_tau, options,
    )?;
    let workers = workers_arg(workers)?;
    let client = client_arg(client)?;
    let name = controller.to_string();
    let reference_v = s.reference;
    let total = start_count(&s);
    let r = match client {
        None => {
            check_parallel_logs("the starts", workers, total, 2, flight_steps(&s))?;
            let work_name = name.clone();
            with_progress(
                py,
                progress,
                total,
                &format!("envelope {name}"),
                move |cancel, done| envelope_range(&work_name, &s, 0..total, workers, cancel, done),
            )?
            .map_err(factory_error)?
        }
        Some(client) => {
            // every setting and the controller checked here, before any task
            let (work_name, work_s) = (name.clone(), s.clone());
            interruptible(py, move |cancel| {
                envelope_range(
                    &work_name,
                    &work_s,
                    0..0,
                    workers,
                    cancel,
                    &AtomicUsize::new(0),
                )
            })?
            .map_err(factory_error)?;
            let kwargs = match options {
                Some(o) => o.copy()?,
                None => PyDict::new(py),
            };
            kwargs.set_item("reference", reference)?;
            kwargs.set_item("starts", starts)?;
            kwargs.set_item("corners", corners)?;
            kwargs.set_item("seed", seed)?;
            kwargs.set_item("duration", duration)?;
            kwargs.set_item("motor_tau", motor_tau)?;
            kwargs.set_item("workers", workers)?;
            let parts = sweep_module(py)?.call_method1(
                "envelope_on",
                (client, &name, total, kwargs, progress, batch_size),
            )?;
            let mut outcomes = Vec::with_capacity(total);
            for part in parts.try_iter()? {
                let part = part?;
                outcomes.extend(
                    part.cast::<PyEnvelopeResult>()?
                        .get()
                        .inner
                        .outcomes
                        .iter()
                        .copied(),
                );
            }
            if outcomes.len() != total {
                return Err(internal_error(format!(
                    "internal error in quadrs: the cluster returned {} outcomes for {total} starts",
                    outcomes.len()
                )));
            }
            EnvelopeResult {
                controller: name,
                outcomes,
            }
        }
    };
    Ok(PyEnvelopeResult::new(py, r, &reference_v))
}

/// One batch of an `envelope` study split across processes: the starts `start..stop` of
/// the study the other arguments describe (what a task of `envelope(..., client=...)`
/// runs on a worker). Not public API.
#[pyfunction]
#[pyo3(name = "_envelope_part", signature = (controller, start, stop, reference=None, starts=1000,
    corners=true, seed=0, duration=25.0, motor_tau=0.0, workers=None, **options))]
#[allow(clippy::too_many_arguments)]
pub fn envelope_part_py(
    py: Python<'_>,
    controller: &str,
    start: usize,
    stop: usize,
    reference: Option<&Bound<'_, PyAny>>,
    #[pyo3(from_py_with = arg::starts)] starts: i128,
    corners: bool,
    #[pyo3(from_py_with = arg::seed)] seed: i128,
    #[pyo3(from_py_with = arg::duration)] duration: f64,
    #[pyo3(from_py_with = arg::motor_tau)] motor_tau: f64,
    #[pyo3(from_py_with = workers_py)] workers: Option<i64>,
    options: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyEnvelopeResult> {
    let s = settings_of(
        reference, starts, corners, seed, duration, motor_tau, options,
    )?;
    let workers = workers_arg(workers)?;
    check_parallel_logs(
        "the starts",
        workers,
        stop.saturating_sub(start),
        2,
        flight_steps(&s),
    )?;
    let name = controller.to_string();
    let reference_v = s.reference;
    let r = interruptible(py, move |cancel| {
        envelope_range(
            &name,
            &s,
            start..stop,
            workers,
            cancel,
            &AtomicUsize::new(0),
        )
    })?
    .map_err(factory_error)?;
    Ok(PyEnvelopeResult::new(py, r, &reference_v))
}
