//! `quadrs.simulate_many` and what every sweep shares: `workers`, a Dask `client`,
//! progress bars, `errors=` and the gathering of results in order.

use super::limits::{
    check_controller_memory, check_log_size, run_bytes, MAX_RUNS, MAX_SWEEP_BYTES, MAX_WORKERS,
    RUN_OVERHEAD_BYTES,
};
use super::options::spec_from_config;
use super::result::PySimResult;
use super::run::{run, RunSpec};
use crate::convert::{arg, scalar};
use crate::errors::{factory_error, size_error, value_error};
use crate::interrupt::interruptible_counted;
use pyo3::exceptions::PyBaseException;
use pyo3::prelude::*;
use pyo3::types::{PyInt, PyList};
use quad_ctrl::factory::FactoryError;
use quad_ctrl::sim::{Cancel, SimResult};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Configurations parsed between two signal checks of `simulate_many` (parsing a
/// million of them takes seconds).
const CONFIGS_PER_SIGNAL_CHECK: usize = 1000;

/// Re-raise `e` with `ctx` in front of its message, keeping its type.
fn with_context(py: Python<'_>, e: PyErr, ctx: &str) -> PyErr {
    let msg = format!("{ctx}: {}", e.value(py));
    match e.get_type(py).call1((msg,)) {
        Ok(v) => PyErr::from_value(v),
        Err(_) => e,
    }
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
