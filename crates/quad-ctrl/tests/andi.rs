//! ANDI: closed-loop S1 targets against NDI with the same gains, the wind estimate,
//! and the defined behaviour on bad measurements and inputs.

use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::prelude::*;

fn andi_for(sc: &Scenario) -> Andi {
    Andi::new(
        Quadrotor::new(sc.params).unwrap(),
        sc.reference,
        AndiSettings::default(),
    )
    .unwrap()
}

#[test]
fn s1_targets_and_better_than_ndi_in_x() {
    let sc = Scenario::s1();
    let mut andi = andi_for(&sc);
    let ra = simulate(&mut andi, &sc).unwrap();
    assert!(!ra.diverged);
    assert_eq!(ra.controller_errors, 0);
    assert_eq!(ra.fallbacks, 0);
    let mse = ra.metrics.mse;
    let m = &ra.metrics;
    println!(
        "ANDI S1: mse {:.3e} {:.3e} {:.3e} m^2, max error {:.3} {:.3} {:.3} m, rpm {:.0}..{:.0}, wind-est rms {:.3} N",
        mse[0], mse[1], mse[2], m.max_error[0], m.max_error[1], m.max_error[2], m.rpm_range.0,
        m.rpm_range.1, m.wind_est_rms.unwrap_or(f64::NAN)
    );
    // measured (docs/controllers.md): 1.4e-4, 7.5e-5, 7.0e-5; target 0.02 on every axis
    for i in 0..3 {
        assert!(mse[i] < 4e-4, "axis {i}: mse {}", mse[i]);
    }
    // wind estimate after the 10 s transient: measured 0.037 N, target 0.3 N
    let w = ra.metrics.wind_est_rms.unwrap();
    assert!(w < 0.3, "wind-estimate rms {w}");

    let mut ndi = Ndi::new(
        Quadrotor::new(sc.params).unwrap(),
        sc.reference,
        NdiSettings::default(),
    )
    .unwrap();
    let rn = simulate(&mut ndi, &sc).unwrap();
    println!("NDI S1 x mse {:.3e} m^2 (true state)", rn.metrics.mse[0]);
    // NDI's inner loop and z gains, a slower x/y outer loop (the hover wobble); estimation
    // plus compensation must still beat true-state NDI where the wind blows
    let (a, n) = (andi.settings().ndi, *ndi.settings());
    assert_eq!(
        (a.att_kp, a.att_kd, a.att_ki),
        (n.att_kp, n.att_kd, n.att_ki)
    );
    assert_eq!((a.kp[2], a.kv[2], a.ki[2]), (n.kp[2], n.kv[2], n.ki[2]));
    assert!(a.kp[0] < n.kp[0] && a.kv[0] < n.kv[0]);
    assert!(
        mse[0] < 0.75 * rn.metrics.mse[0],
        "andi x {} vs ndi x {}",
        mse[0],
        rn.metrics.mse[0]
    );
}

#[test]
fn uses_only_measurement_and_input() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    let mut a = andi_for(&sc);
    let mut b = andi_for(&sc);
    let mut y = State::zeros();
    y[0] = 0.01;
    let u = model.hover_input();
    for k in 0..5 {
        let t = 0.02 * k as f64;
        let mut bad_state = State::repeat(f64::NAN);
        bad_state[3] = 100.0;
        let oa = Observation {
            state: bad_state,
            measurement: y,
            last_input: u,
        };
        let ob = Observation::perfect(y, u);
        assert_eq!(a.step(t, &oa).unwrap(), b.step(t, &ob).unwrap());
    }
}

#[test]
fn bad_measurement_or_input_falls_back_with_finite_command() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    let (lo, hi) = (
        sc.limits.thrust_min(&sc.params),
        sc.limits.thrust_max(&sc.params),
    );
    let ok = |u: &Input| u.iter().all(|f| f.is_finite() && *f >= lo && *f <= hi);
    let mut andi = andi_for(&sc);
    let u = andi
        .step(
            0.0,
            &Observation::perfect(State::zeros(), model.hover_input()),
        )
        .unwrap();
    assert!(ok(&u));
    assert_eq!(andi.fallback_count(), 0);
    // non-finite measurement: update skipped, predict only
    let mut y = State::zeros();
    y[4] = f64::NAN;
    let u = andi.step(0.02, &Observation::perfect(y, u)).unwrap();
    assert!(ok(&u));
    assert_eq!(andi.fallback_count(), 1);
    assert_eq!(andi.skipped_updates(), 1);
    // non-finite last input: predicts with its own last command
    let u = andi
        .step(
            0.04,
            &Observation::perfect(State::zeros(), Input::repeat(f64::INFINITY)),
        )
        .unwrap();
    assert!(ok(&u));
    assert_eq!(andi.fallback_count(), 2);
    assert!(andi.wind_estimate().unwrap().iter().all(|v| v.is_finite()));
    assert!(andi.state_estimate().unwrap().iter().all(|v| v.is_finite()));
    // reset clears the counters and the estimate
    andi.reset();
    assert_eq!(andi.fallback_count(), 0);
    assert_eq!(andi.state_estimate().unwrap(), State::zeros());
}

#[test]
fn settings_are_validated() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut s = AndiSettings::default();
    s.ukf.dt = 0.01;
    assert!(matches!(
        Andi::new(model, AnyReference::default(), s),
        Err(CtrlError::InvalidSetting { name: "ukf.dt", .. })
    ));
    let mut s = AndiSettings::default();
    s.x0[2] = f64::NAN;
    assert!(Andi::new(model, AnyReference::default(), s).is_err());
    let mut s = AndiSettings::default();
    s.ndi.kv[0] = 0.0;
    assert!(Andi::new(model, AnyReference::default(), s).is_err());
}
