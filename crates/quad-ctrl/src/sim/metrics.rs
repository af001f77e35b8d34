//! Summary metrics of a closed-loop run (the report's tables and more).

use super::log::SimLog;
use super::scenario::Scenario;
use nalgebra::Vector3;
use quad_dyn::Params;

/// Time after the start after which the wind-estimate error is measured (s): the
/// filter's transient.
pub const WIND_EST_SETTLE: f64 = 10.0;

/// Summary of a run. Means are over control instants (uniformly spaced).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Per-axis mean-square position error (m^2), the report's Tables 4.1-6.1.
    pub mse: Vector3<f64>,
    /// Per-axis root-mean-square position error (m).
    pub rms: Vector3<f64>,
    /// Per-axis maximum absolute position error (m).
    pub max_error: Vector3<f64>,
    /// Time with at least one rotor clamped by the limits (s).
    pub saturation_time: f64,
    /// Largest excess of `|vz|` over the scenario's [`Scenario::vz_limit`] (m/s), 0 if
    /// never exceeded (report eq. 4.27).
    pub vz_violation: f64,
    /// Largest `|vz|` seen (m/s).
    pub max_abs_vz: f64,
    /// Control effort `int |u - u_hover|^2 dt` (N^2 s).
    pub control_effort: f64,
    /// Lowest and highest rotor speed commanded (rpm).
    pub rpm_range: (f64, f64),
    /// RMS norm of the wind-estimate error after [`WIND_EST_SETTLE`] (N), if estimated.
    pub wind_est_rms: Option<f64>,
    /// Median controller compute time per step (s).
    pub compute_median: f64,
    /// Maximum controller compute time per step (s).
    pub compute_max: f64,
}

impl Metrics {
    /// Compute the summary of a log.
    pub fn from_log(log: &SimLog, p: &Params, scenario: &Scenario) -> Self {
        let n = log.t.len().max(1) as f64;
        let dt = scenario.control_dt();
        let mut se = Vector3::zeros();
        let mut max_error = Vector3::<f64>::zeros();
        let mut max_abs_vz: f64 = 0.0;
        let mut effort = 0.0;
        let mut rpm_lo = f64::INFINITY;
        let mut rpm_hi: f64 = 0.0;
        let hover = p.hover_thrust();
        for k in 0..log.t.len() {
            let e = log.x[k].fixed_rows::<3>(0) - log.x_ref[k].fixed_rows::<3>(0);
            for i in 0..3 {
                se[i] += e[i] * e[i];
                max_error[i] = max_error[i].max(e[i].abs());
            }
            max_abs_vz = max_abs_vz.max(log.x[k][5].abs());
            effort += log.u[k].map(|f| (f - hover) * (f - hover)).sum() * dt;
            for r in log.rpm[k].iter() {
                rpm_lo = rpm_lo.min(*r);
                rpm_hi = rpm_hi.max(*r);
            }
        }
        let mse = se / n;
        let wind_est_rms = log.wind_est.as_ref().map(|w| {
            let mut s = 0.0;
            let mut c = 0usize;
            for ((t, est), truth) in log.t.iter().zip(w.iter()).zip(log.wind.iter()) {
                if *t - scenario.t0 >= WIND_EST_SETTLE {
                    s += (est - truth).norm_squared();
                    c += 1;
                }
            }
            (s / c.max(1) as f64).sqrt()
        });
        let mut ct = log.compute_time.clone();
        ct.sort_by(|a, b| a.total_cmp(b));
        let compute_median = if ct.is_empty() { 0.0 } else { ct[ct.len() / 2] };
        let compute_max = ct.last().copied().unwrap_or(0.0);
        Self {
            mse,
            rms: mse.map(f64::sqrt),
            max_error,
            saturation_time: log.saturated.iter().filter(|s| **s).count() as f64 * dt,
            vz_violation: (max_abs_vz - scenario.vz_limit).max(0.0),
            max_abs_vz,
            control_effort: effort,
            rpm_range: (if rpm_lo.is_finite() { rpm_lo } else { 0.0 }, rpm_hi),
            wind_est_rms,
            compute_median,
            compute_max,
        }
    }
}
