//! The closed-loop runner. One control tick, top to bottom:
//!
//! ```text
//! sensors.measure(x)            -> Observation { state, measurement, last_input }
//! controller.step(t, &obs)      -> u_cmd          (estimator and solver inside)
//! limits.saturate(u_cmd)        -> u_applied      (the plant's actuator limits)
//! RK4 substeps of the plant     -> x              (input and wind held per substep)
//! ```
//!
//! The plant is RK4 at the scenario's plant step, the controller runs at the control
//! rate with a zero-order hold, and everything is logged ([`SimLog`]). The log is
//! preallocated (after a size check), so a run allocates nothing after its start; a
//! [`Cancel`] flag raised from another thread stops it within one control step, or
//! within 1024 plant steps when a control period holds more.

use super::log::{SimLog, SimResult};
use super::metrics::Metrics;
use super::scenario::{Scenario, DIVERGENCE_RADIUS};
use super::sensors::Sensors;
use crate::control::{Controller, Observation};
use crate::error::CtrlError;
use nalgebra::Vector3;
use quad_dyn::{rk4_step, Quadrotor, Reference};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A flag another thread raises to stop runs early (Ctrl-C in Python). Cloning
/// shares the flag.
#[derive(Debug, Clone, Default)]
pub struct Cancel(Option<Arc<AtomicBool>>);

impl Cancel {
    /// A flag that can be raised with [`Cancel::cancel`].
    pub fn new() -> Self {
        Self(Some(Arc::new(AtomicBool::new(false))))
    }

    /// A flag that is never raised (plain runs).
    pub fn never() -> Self {
        Self(None)
    }

    /// Raise the flag: every run holding it stops at its next check.
    pub fn cancel(&self) {
        if let Some(f) = &self.0 {
            f.store(true, Ordering::Relaxed);
        }
    }

    /// Whether the flag was raised.
    #[inline]
    pub fn is_cancelled(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// `Err(Interrupted)` once the flag is raised.
    #[inline]
    pub fn check(&self) -> Result<(), CtrlError> {
        if self.is_cancelled() {
            Err(CtrlError::Interrupted)
        } else {
            Ok(())
        }
    }
}

/// Plant steps between two checks of the [`Cancel`] flag inside one control period.
const CANCEL_CHECK_SUBSTEPS: usize = 1024;

/// Run `ctrl` on `scenario`. Setup errors (invalid scenario, a log over
/// [`super::log::MAX_LOG_BYTES`]) are returned before anything runs; during the run
/// nothing is allocated beyond the preallocated log.
pub fn simulate<C: Controller + ?Sized>(
    ctrl: &mut C,
    scenario: &Scenario,
) -> Result<SimResult, CtrlError> {
    simulate_with(ctrl, scenario, &Cancel::never())
}

/// [`simulate`], stopping with [`CtrlError::Interrupted`] when `cancel` is raised.
pub fn simulate_with<C: Controller + ?Sized>(
    ctrl: &mut C,
    scenario: &Scenario,
    cancel: &Cancel,
) -> Result<SimResult, CtrlError> {
    scenario.validate()?;
    let model = Quadrotor::new(scenario.params)?;
    let mut disturbance = scenario.wind.build(scenario.seed)?;
    let mut sensors = Sensors::new(&scenario.sensor_noise, scenario.seed);
    let substeps = scenario.substeps()?;
    let n = scenario.control_steps();
    let h = scenario.plant_dt;
    let tc = scenario.control_dt();
    let p = scenario.params;
    let lo = scenario.limits.thrust_min(&p);
    let hi = scenario.limits.thrust_max(&p);

    let mut log = SimLog::with_capacity(
        n,
        ctrl.wind_estimate().is_some(),
        "the log of `duration` x `control_rate` steps",
    )?;

    let mut x = scenario.x0;
    let mut u_applied = model.hover_input();
    let mut controller_errors = 0u64;
    let mut diverged = false;
    for k in 0..n {
        cancel.check()?;
        let t = k as f64 * tc;
        let obs = Observation {
            state: x,
            measurement: sensors.measure(&x),
            last_input: u_applied,
        };
        let start = Instant::now();
        let result = ctrl.step(t, &obs);
        let elapsed = start.elapsed().as_secs_f64();
        let u_cmd = match result {
            Ok(u) => u,
            Err(_) => {
                controller_errors += 1;
                u_applied
            }
        };
        let (u_sat, clamped) = scenario.limits.saturate(&p, &u_cmd);
        u_applied = u_sat;
        // "in saturation": clamped here, or already at a limit (clamped by the controller)
        let at_limit = u_applied
            .iter()
            .any(|f| (f - lo).abs() <= 1e-9 * hi || (f - hi).abs() <= 1e-9 * hi);

        log.t.push(t);
        log.x.push(x);
        log.x_ref.push(scenario.reference.sample(t).state());
        log.u.push(u_applied);
        log.rpm.push(u_applied.map(|f| p.rotor_rpm(f)));
        log.wind.push(disturbance.mean_force(t));
        if let Some(w) = log.wind_est.as_mut() {
            w.push(ctrl.wind_estimate().unwrap_or_else(Vector3::zeros));
        }
        log.saturated.push(clamped || at_limit);
        log.compute_time.push(elapsed);

        for i in 0..substeps {
            if i % CANCEL_CHECK_SUBSTEPS == CANCEL_CHECK_SUBSTEPS - 1 {
                cancel.check()?;
            }
            let ti = t + i as f64 * h;
            let f = disturbance.step_force(ti);
            x = rk4_step(&model, &x, &u_applied, &f, h);
        }
        if !x.iter().all(|v| v.is_finite()) || x.fixed_rows::<3>(0).norm() > DIVERGENCE_RADIUS {
            diverged = true;
            break;
        }
    }
    let metrics = Metrics::from_log(&log, &p, scenario);
    Ok(SimResult {
        log,
        metrics,
        controller_errors,
        fallbacks: ctrl.fallback_count(),
        diverged,
    })
}
