//! `SimResult`, the log of a run as numpy arrays: metrics, `.npz` and CSV export,
//! pickling.

use crate::convert::{rows_to_py, slice_to_py};
use crate::errors::value_error;
use crate::pickle;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use quad_ctrl::sim::log::SimLog;
use quad_ctrl::sim::{Loss, Metrics, SimResult};
use quad_dyn::NX;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::PathBuf;

/// Rows of `save_csv` written between two signal checks (about 12 MB).
const CSV_ROWS_PER_CHUNK: usize = 20_000;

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
