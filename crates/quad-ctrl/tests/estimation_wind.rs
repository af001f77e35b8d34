//! Wind estimation on S1-like conditions, open loop.
//!
//! The NDI/ANDI controllers are built elsewhere, so the trajectory comes from a
//! test-only "truth" controller: a cascaded PD on the *true* state with the *true*
//! S1 wind fed forward (exact attitude inversion through `rotational_terms`). It
//! flies the S1 figure-8 in the S1 gust, through the crate's closed-loop runner
//! (`sim::simulate`: RK4 plant at 1 ms, 50 Hz ZOH, rotor limits, S1 sensor noise,
//! seed 0). The controller also runs a [`WindUkf`] on the noisy measurements and
//! the applied thrusts (`Observation::last_input`), exactly what ANDI will see;
//! the estimate never feeds back into the control, so the filter is tested open
//! loop, and the runner's metrics compute the wind-estimate RMS error after 10 s.

use nalgebra::Vector3;
use quad_ctrl::estimation::{MeasurementSet, WindUkf, WindUkfSettings};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::{Disturbance, Input, Quadrotor, Reference, State, StateExt};

struct TruthPd {
    model: Quadrotor,
    reference: quad_dyn::AnyReference,
    wind: Disturbance,
    ukf: WindUkf,
    first: bool,
    x0: State,
    errors: u64,
}

impl TruthPd {
    fn new(scenario: &Scenario, settings: WindUkfSettings, x0_est: State) -> Self {
        let model = Quadrotor::new(scenario.params).unwrap();
        Self {
            model,
            reference: scenario.reference,
            wind: scenario.wind.build(scenario.seed).unwrap(),
            ukf: WindUkf::new(model, settings, x0_est).unwrap(),
            first: true,
            x0: scenario.x0,
            errors: 0,
        }
    }

    fn control(&self, t: f64, x: &State) -> Input {
        let p = self.model.params();
        let r = self.reference.sample(t);
        let (kp, kd) = (4.0, 4.0);
        let f_wind = self.wind.mean_force(t);
        let a_d = r.acc + (r.pos - x.position()) * kp + (r.vel - x.velocity()) * kd;
        // m a = T b3 - drag v - m g e3 + F
        let f_d =
            a_d * p.mass + x.velocity() * p.drag + Vector3::new(0.0, 0.0, p.mass * p.g) - f_wind;
        let thrust = f_d.norm();
        let b3 = f_d / thrust;
        // yaw 0: b3 = [cos(phi) sin(theta), -sin(phi), cos(phi) cos(theta)]
        let phi_d = (-b3[1]).clamp(-1.0, 1.0).asin();
        let theta_d = b3[0].atan2(b3[2]);
        let eta_d = Vector3::new(phi_d, theta_d, r.yaw);
        let (wn, zeta) = (12.0, 0.9);
        let etadd = (eta_d - x.euler()) * (wn * wn) - x.euler_rates() * (2.0 * zeta * wn);
        let rt = self.model.rotational_terms(&x.euler(), &x.euler_rates());
        // J etadd = W^T M + dL - J' etadot  =>  M = W^-T (J etadd - dL + J' etadot)
        let rhs = rt.j * etadd - rt.dl_deta + rt.jdot_etadot;
        let m_b = rt.w.transpose().try_inverse().unwrap() * rhs;
        let wrench = nalgebra::Vector4::new(thrust, m_b[0], m_b[1], m_b[2]);
        self.model.mixer().thrusts(&wrench)
    }
}

impl Controller for TruthPd {
    fn name(&self) -> &'static str {
        "truth-pd"
    }

    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, CtrlError> {
        if !self.first && self.ukf.predict(&obs.last_input).is_err() {
            self.errors += 1;
        }
        self.first = false;
        if self.ukf.update(&obs.measurement).is_err() {
            self.errors += 1;
        }
        Ok(self.control(t, &obs.state))
    }

    fn reset(&mut self) {
        self.ukf.reset(&self.x0).unwrap();
        self.first = true;
    }

    fn wind_estimate(&self) -> Option<Vector3<f64>> {
        Some(self.ukf.wind())
    }
}

/// Run S1 for `duration` s with the filter started at `x0_est` (the plant starts at
/// rest at the origin); return (wind RMS error after 10 s, tracking MSE, the
/// controller, the log).
fn run_from(
    settings: WindUkfSettings,
    scenario: Scenario,
    x0_est: State,
) -> (f64, Vector3<f64>, TruthPd, quad_ctrl::sim::SimLog) {
    let mut ctrl = TruthPd::new(&scenario, settings, x0_est);
    let res = simulate(&mut ctrl, &scenario).unwrap();
    assert!(!res.diverged, "truth controller diverged");
    assert_eq!(res.controller_errors, 0);
    (
        res.metrics.wind_est_rms.unwrap(),
        res.metrics.mse,
        ctrl,
        res.log,
    )
}

fn run(settings: WindUkfSettings, duration: f64) -> (f64, Vector3<f64>, TruthPd) {
    let scenario = Scenario {
        duration,
        ..Scenario::s1()
    };
    let (rms, mse, ctrl, _) = run_from(settings, scenario, State::zeros());
    (rms, mse, ctrl)
}

#[test]
fn s1_wind_estimate_rms_below_0p3_n_with_full_set() {
    let (rms, mse, ctrl) = run(WindUkfSettings::default(), 100.0);
    eprintln!("full set: wind RMS error after 10 s = {rms:.4} N, tracking MSE = {mse:?}");
    assert_eq!(ctrl.errors, 0);
    assert_eq!(ctrl.ukf.recoveries(), 0);
    // the truth controller flies the figure-8 (so the test covers large tilts)
    assert!(
        mse.max() < 0.5,
        "trajectory generator tracks poorly: {mse:?}"
    );
    assert!(rms <= 0.3, "wind RMS error {rms} N > 0.3 N");
}

/// The report's set (eq. 6.16): position, yaw and the tilt/wind split are
/// unobservable at hover (the erratum documented in `estimation`). Hovering in still
/// air with the filter started at a 0.05 rad roll and pitch error, the filter on
/// eq. 6.16 keeps a wind bias of about `m g 0.05 = 0.23 N` per horizontal axis for
/// good (it fits the observable sum `g tilt + F / m`, never the split); on the full
/// set the error vanishes.
#[test]
fn s1_report_set_cannot_split_tilt_from_wind() {
    let mut x0_est = State::zeros();
    x0_est[6] = 0.05;
    x0_est[7] = 0.05;
    let mean_err = |set| {
        let settings = WindUkfSettings {
            measurement: set,
            ..WindUkfSettings::default()
        };
        let scenario = Scenario {
            duration: 40.0,
            wind: quad_ctrl::sim::scenario::WindSpec::None,
            reference: quad_dyn::AnyReference::Hover(
                quad_dyn::Hover::new(Vector3::zeros(), 0.0).unwrap(),
            ),
            ..Scenario::s1()
        };
        let (_, _, ctrl, log) = run_from(settings, scenario, x0_est);
        assert_eq!(ctrl.errors, 0);
        let w = log.wind_est.as_ref().unwrap();
        let mut e = Vector3::zeros();
        let mut n = 0.0;
        for ((t, we), wt) in log.t.iter().zip(w).zip(&log.wind) {
            if *t >= 20.0 {
                e += we - wt;
                n += 1.0;
            }
        }
        (e / n, ctrl.ukf.state())
    };
    let (e_report, x_report) = mean_err(MeasurementSet::Report);
    let (e_full, _) = mean_err(MeasurementSet::Full);
    eprintln!(
        "mean wind error over 20..40 s: report {:?}, full {:?}; report tilt {:?}",
        e_report.as_slice(),
        e_full.as_slice(),
        x_report.fixed_rows::<2>(6).as_slice()
    );
    let mg = 0.468 * 9.81 * 0.05;
    // x: theta error +0.05 => F_x error -m g 0.05; y: phi error +0.05 => F_y error +m g 0.05
    assert!(
        e_report[0] < -0.5 * mg && e_report[1] > 0.5 * mg,
        "{e_report:?}"
    );
    assert!(e_full.xy().norm() < 0.1 * mg, "{e_full:?}");
}

/// The integrated random walk (ANDI's filter, [`WindUkfSettings::integrated`]) on the
/// same open-loop S1 run: it follows the gust better than the report's random walk
/// although its random walks are far slower, and at hover in still air its wind
/// estimate moves much less (what the hover wobble needs).
#[test]
fn integrated_random_walk_tracks_the_gust_and_is_quieter_at_hover() {
    let (rms_rw, _, _) = run(WindUkfSettings::default(), 100.0);
    let (rms_irw, _, ctrl) = run(WindUkfSettings::integrated(), 100.0);
    eprintln!("S1 wind RMS error after 10 s: random walk {rms_rw:.4} N, integrated {rms_irw:.4} N");
    assert_eq!(ctrl.errors, 0);
    assert_eq!(ctrl.ukf.recoveries(), 0);
    assert!(rms_irw < rms_rw, "{rms_irw} vs {rms_rw}");
    let spread = |settings| {
        let scenario = Scenario {
            duration: 20.0,
            wind: quad_ctrl::sim::scenario::WindSpec::None,
            reference: quad_dyn::AnyReference::Hover(
                quad_dyn::Hover::new(Vector3::zeros(), 0.0).unwrap(),
            ),
            ..Scenario::s1()
        };
        let (_, _, _, log) = run_from(settings, scenario, State::zeros());
        let w = log.wind_est.as_ref().unwrap();
        let (mut s, mut n) = (0.0, 0.0);
        for (t, we) in log.t.iter().zip(w) {
            if *t >= 5.0 {
                s += we[0] * we[0] + we[1] * we[1];
                n += 2.0;
            }
        }
        (s / n).sqrt()
    };
    let (h_rw, h_irw) = (
        spread(WindUkfSettings::default()),
        spread(WindUkfSettings::integrated()),
    );
    eprintln!("hover, no wind: horizontal wind-estimate RMS random walk {h_rw:.4} N, integrated {h_irw:.4} N");
    assert!(h_irw < 0.5 * h_rw, "{h_irw} vs {h_rw}");
}
