//! The closed-loop runner: RK4 plant at the plant step, controller at the control
//! rate with zero-order hold, actuator limits in the plant, full log.

use crate::controller::{Controller, Observation};
use crate::error::CtrlError;
use crate::metrics::Metrics;
use crate::scenario::Scenario;
use crate::sensors::Sensors;
use nalgebra::Vector3;
use quad_dyn::{rk4_step, Input, Quadrotor, Reference, State};
use std::time::Instant;

/// Everything logged at each control instant (arrays of equal length, one row per control step).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SimLog {
    /// Time of the control instant (s).
    pub t: Vec<f64>,
    /// True state at the control instant.
    pub x: Vec<State>,
    /// Reference state at the control instant: position, velocity, yaw; other entries 0.
    pub x_ref: Vec<State>,
    /// Rotor thrusts applied over the following control period, after the limits (N).
    pub u: Vec<Input>,
    /// Rotor speeds of `u` (rpm).
    pub rpm: Vec<Input>,
    /// True external force at the control instant (N, inertial), without the noise part.
    pub wind: Vec<Vector3<f64>>,
    /// The controller's wind estimate (N), if it estimates one.
    pub wind_est: Option<Vec<Vector3<f64>>>,
    /// Whether any rotor was at an actuator limit (clamped by the plant or by the controller).
    pub saturated: Vec<bool>,
    /// Wall-clock time spent in `Controller::step` (s).
    pub compute_time: Vec<f64>,
}

/// The outcome of a run: the log, a summary, and what went wrong if anything.
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Per-step log.
    pub log: SimLog,
    /// Summary metrics over the logged steps.
    pub metrics: Metrics,
    /// Control steps on which the controller returned an error; the plant then held
    /// the previous command.
    pub controller_errors: u64,
    /// Steps on which the controller applied its internal fallback.
    pub fallbacks: u64,
    /// True if the run stopped early because the state became non-finite or left
    /// the 10 km box (the log ends there).
    pub diverged: bool,
}

/// The reference as a state vector (position, velocity and yaw set; the rest 0).
pub fn reference_state(r: &quad_dyn::RefPoint) -> State {
    let mut x = State::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&r.pos);
    x.fixed_rows_mut::<3>(3).copy_from(&r.vel);
    x[8] = r.yaw;
    x
}

/// Run `ctrl` on `scenario`. Setup errors (invalid scenario) are returned; during the
/// run nothing is allocated beyond the preallocated log.
pub fn simulate<C: Controller + ?Sized>(
    ctrl: &mut C,
    scenario: &Scenario,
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

    let estimates_wind = ctrl.wind_estimate().is_some();
    let mut log = SimLog {
        t: Vec::with_capacity(n),
        x: Vec::with_capacity(n),
        x_ref: Vec::with_capacity(n),
        u: Vec::with_capacity(n),
        rpm: Vec::with_capacity(n),
        wind: Vec::with_capacity(n),
        wind_est: estimates_wind.then(|| Vec::with_capacity(n)),
        saturated: Vec::with_capacity(n),
        compute_time: Vec::with_capacity(n),
    };

    let mut x = scenario.x0;
    let mut u_applied = model.hover_input();
    let mut controller_errors = 0u64;
    let mut diverged = false;
    for k in 0..n {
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
        log.x_ref
            .push(reference_state(&scenario.reference.sample(t)));
        log.u.push(u_applied);
        log.rpm.push(u_applied.map(|f| p.rotor_rpm(f)));
        log.wind.push(disturbance.mean_force(t));
        if let Some(w) = log.wind_est.as_mut() {
            w.push(ctrl.wind_estimate().unwrap_or_else(Vector3::zeros));
        }
        log.saturated.push(clamped || at_limit);
        log.compute_time.push(elapsed);

        for i in 0..substeps {
            let ti = t + i as f64 * h;
            let f = disturbance.step_force(ti);
            x = rk4_step(&model, &x, &u_applied, &f, h);
        }
        if !x.iter().all(|v| v.is_finite()) || x.fixed_rows::<3>(0).norm() > 1e4 {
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
