//! Python arguments into a [`RunSpec`]: the scenario keywords of `simulate`, a
//! `simulate_many` configuration, controller options.

use super::run::RunSpec;
use crate::convert::{positive, scalar, vector};
use crate::errors::value_error;
use crate::params::PyParams;
use nalgebra::Vector3;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};
use quad_ctrl::estimation::SensorNoise;
use quad_ctrl::factory::{OptValue, Options};
use quad_ctrl::sim::{Scenario, WindSpec};
use quad_dyn::{AnyReference, Hover, Params, NX};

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

pub(super) fn spec_from_config(item: &Bound<'_, PyAny>) -> PyResult<RunSpec> {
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
