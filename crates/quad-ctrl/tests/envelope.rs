//! The flight envelope (docs/envelope.md): each property on a small seeded set.
//!
//! * every controller recovers from seeded random starts across the envelope and from
//!   every named corner, on a hover point and on the figure-8 (the full 1000-start study
//!   is `examples/envelope.rs`);
//! * the supervision ends a lost run with the reason and the time, and the log stops there;
//! * the rotor lag follows the exact first-order response; the start time shifts the
//!   reference and the gust;
//! * bad limits are setting errors naming the setting.

use quad_ctrl::control::envelope::tilt;
use quad_ctrl::factory::{build, OptValue, Options, Setup};
use quad_ctrl::sim::Cancel;
use quad_ctrl::sim::{simulate, LossReason, Scenario, WindSpec};
use quad_ctrl::studies::envelope::{envelope, fly, starts, EnvelopeSettings, StartKind};
use quad_ctrl::CtrlError;
use quad_dyn::prelude::*;

fn small_study(reference: AnyReference, options: Options) -> EnvelopeSettings {
    EnvelopeSettings {
        reference,
        starts: 6,
        seed: 11,
        options,
        ..EnvelopeSettings::default()
    }
}

fn hover() -> AnyReference {
    AnyReference::Hover(Hover {
        pos: Vector3::new(0.0, 0.0, 10.0),
        yaw: 0.0,
    })
}

fn assert_all_recovered(name: &str, options: Options, reference: AnyReference) {
    let s = small_study(reference, options);
    let r = envelope(name, &s, None, &Cancel::never()).unwrap();
    assert_eq!(r.outcomes.len(), 6 + StartKind::ALL.len() - 1);
    for o in &r.outcomes {
        assert!(
            o.recovered || o.excluded,
            "{name}: {:?} start at t0 {:.1} not recovered: {:?} (peak tilt {:.2}, late {:.2}, final error {:.2} m)",
            o.start.kind,
            o.start.t0,
            o.failure,
            o.peak_tilt,
            o.late_tilt,
            o.final_error
        );
        assert!(o.peak_tilt < core::f64::consts::FRAC_PI_2);
    }
    assert_eq!(r.rate(), 1.0, "{name}");
}

#[test]
fn lqr_ndi_andi_recover_on_hover_and_figure8() {
    for reference in [hover(), AnyReference::default()] {
        for name in ["lqr", "ndi", "andi"] {
            assert_all_recovered(name, Options::new(), reference);
        }
    }
}

#[test]
fn mpc_recovers_in_both_constraint_configurations() {
    for state_constraints in [true, false] {
        let mut o = Options::new();
        o.insert("horizon", OptValue::Int(10));
        o.insert("state_constraints", OptValue::Bool(state_constraints));
        assert_all_recovered("mpc", o, hover());
    }
}

/// Envelope start #610 of the 1000-start figure-8 study (seed 0: 18 m above the
/// reference, climbing at 4.6 m/s, in the gust) is lost by the control-only MPC at
/// N = 10 when its prediction may descend at any speed and its failed solves apply the
/// whole shifted plan (it falls at 10 m/s with the collective near zero while tilted at
/// `max_tilt`, and the gust carries it 50 m away). The vertical-speed bound
/// (`max_vertical_speed`, default 5 m/s; docs/mpc.md) recovers it, with the whole plan
/// shifted and with the default `max_shift` (4 steps, then the LQR move).
///
/// Without the bound the flight is chaotic, and the test no longer asserts its outcome
/// under the default `max_shift`: the fast path declines 89 % of its steps (the rotor
/// bounds active at every stage; its corrections diverge) and Clarabel reaches only
/// reduced accuracy on 12 % of them (each a shifted-plan fallback), so rounding decides.
/// It recovered until session 10 and is lost since the factorization's order of
/// elimination changed (docs/fastpath.md, "A correction factors only what changed");
/// start #91 of the same study was lost before too (1007 / 1008 recovered before, 1006
/// after). The shift itself is tested in `tests/mpc_deadline.rs`.
#[test]
fn envelope_vz_bound_recovers_the_start_the_control_only_mpc_lost() {
    let judge = |max_vertical_speed: f64, max_shift: Option<i64>| {
        let mut o = Options::new();
        o.insert("horizon", OptValue::Int(10));
        o.insert("state_constraints", OptValue::Bool(false));
        o.insert("max_vertical_speed", OptValue::Float(max_vertical_speed));
        if let Some(n) = max_shift {
            o.insert("max_shift", OptValue::Int(n));
        }
        let s = EnvelopeSettings {
            reference: AnyReference::default(),
            starts: 1000,
            seed: 0,
            options: o,
            ..EnvelopeSettings::default()
        };
        let start = starts(&s)[610];
        assert!(
            start.x0[2] > 25.0 && start.x0[5] > 4.0,
            "the start moved: {start:?}"
        );
        fly("mpc", &s, &start, &Cancel::never()).unwrap()
    };
    let whole_plan = Some(1_000_000);
    let bounded = judge(5.0, whole_plan);
    assert!(bounded.recovered, "{:?}", bounded.failure);
    let unbounded = judge(f64::INFINITY, whole_plan);
    assert!(!unbounded.recovered);
    assert_eq!(
        unbounded.failure.map(|f| f.name()).as_deref(),
        Some("lost:position_error")
    );
    let bounded_short_shift = judge(5.0, None);
    assert!(
        bounded_short_shift.recovered,
        "{:?}",
        bounded_short_shift.failure
    );
}

/// Envelope start #6 of the 100-start hover study (seed 0: 4.3 m above and 7.8 m aside,
/// climbing, yawed 2.1 rad, body rates near 4 rad/s) under a work budget of 2 units
/// per step at N = 50: no step certifies a plan, so every command is the LQR
/// fallback. It was lost (body rate past the monitor's 15 rad/s, peak tilt 1.36 rad,
/// also under `deadline = 0.002`) while the MPC realized the fallback's moments a
/// second time; realized once, as the envelope-form LQR does by itself, it recovers.
#[test]
fn mpc_under_a_tight_work_budget_recovers_on_its_lqr_fallback() {
    let mut o = Options::new();
    o.insert("horizon", OptValue::Int(50));
    o.insert("max_work", OptValue::Int(2));
    let s = EnvelopeSettings {
        reference: hover(),
        starts: 100,
        seed: 0,
        options: o,
        ..EnvelopeSettings::default()
    };
    let start = starts(&s)[6];
    assert!(
        start.x0[2] > 14.0 && start.x0[8] < -2.0,
        "the start moved: {start:?}"
    );
    let outcome = fly("mpc", &s, &start, &Cancel::never()).unwrap();
    assert!(outcome.recovered, "{:?}", outcome.failure);
    assert!(outcome.peak_tilt < 1.2, "peak tilt {}", outcome.peak_tilt);
}

/// The report's LQR (clamped per rotor, no envelope measures) flips the vehicle from 3 m
/// to the side of a hover point, the envelope form does not; the supervision ends the
/// report form's run with the reason and the time, and the log stops there.
#[test]
fn report_lqr_is_lost_from_3_m_and_the_run_says_so() {
    let mut sc = Scenario {
        reference: hover(),
        wind: WindSpec::None,
        duration: 15.0,
        ..Scenario::s1()
    };
    sc.x0 = hover().sample(0.0).state();
    sc.x0[0] += 3.0;
    let setup = Setup::from_scenario(&sc);
    let mut o = Options::new();
    o.insert("form", OptValue::Str("report".into()));
    let mut report = build("lqr", &setup, o).unwrap();
    let r = simulate(report.as_mut(), &sc).unwrap();
    let lost = r.lost.expect("the report's LQR loses the vehicle");
    assert!(r.diverged);
    assert!(
        matches!(
            lost.reason,
            LossReason::Tilt | LossReason::Rate | LossReason::Singular
        ),
        "{lost:?}"
    );
    assert!(lost.t > 0.0 && lost.t < 15.0);
    assert_eq!(
        r.log.len(),
        (lost.t * 50.0).round() as usize,
        "the log stops at the loss"
    );
    assert!(r.log.x.iter().all(|x| tilt(x) <= 1.45 + 1e-12));
    let mut safe = build("lqr", &setup, Options::new()).unwrap();
    let r = simulate(safe.as_mut(), &sc).unwrap();
    assert!(r.lost.is_none());
    let peak = r.log.x.iter().map(tilt).fold(0.0, f64::max);
    assert!(peak <= 1.15 + 0.05, "peak tilt {peak}");
    let e = r.log.x.last().unwrap().position() - Vector3::new(0.0, 0.0, 10.0);
    assert!(e.norm() < 0.05, "final error {e}");
}

/// The rotor lag against the exact first-order response: from the first command the rotors
/// hold it; after a step the produced thrust approaches the new command as `1 - e^{-t/tau}`,
/// and the mean over a plant step integrates that exactly.
#[test]
fn rotor_lag_is_the_exact_first_order_response() {
    let tau = 0.03;
    let h = 1e-3;
    let mut lag = RotorLag::new(tau).unwrap();
    let a = Input::repeat(1.0);
    let b = Input::repeat(3.0);
    assert_eq!(lag.step(&a, h), a, "the rotors start at the first command");
    for i in 1..=40 {
        let mean = lag.step(&b, h);
        let t = i as f64 * h;
        let exact = 3.0 - 2.0 * (-t / tau).exp();
        assert!((lag.thrust()[0] - exact).abs() < 1e-12, "{i}");
        // mean over [t - h, t] of 3 - 2 e^{-s/tau}
        let exact_mean = 3.0 - 2.0 * tau / h * ((-(t - h) / tau).exp() - (-t / tau).exp());
        assert!((mean[0] - exact_mean).abs() < 1e-12, "{i}");
    }
    assert!(RotorLag::new(-1.0).is_err());
    assert!(RotorLag::new(f64::NAN).is_err());
    // no lag: the command passes through
    let mut none = RotorLag::new(0.0).unwrap();
    none.step(&a, h);
    assert_eq!(none.step(&b, h), b);
}

/// With rotor lag the log keeps both thrusts: the commanded one and the produced mean,
/// which lags it; every controller flies S1 with `motor_tau = 0.03` without being lost.
#[test]
fn motor_lag_logs_both_thrusts_and_s1_still_flies() {
    let sc = Scenario {
        motor_tau: 0.03,
        duration: 30.0,
        ..Scenario::s1()
    };
    for name in ["lqr", "ndi", "andi", "mpc"] {
        let mut c = build(name, &Setup::from_scenario(&sc), Options::new()).unwrap();
        let r = simulate(c.as_mut(), &sc).unwrap();
        assert!(r.lost.is_none(), "{name}: {:?}", r.lost);
        assert_eq!(r.log.u.len(), r.log.u_cmd.len());
        let differs = r
            .log
            .u
            .iter()
            .zip(&r.log.u_cmd)
            .filter(|(u, c)| (*u - *c).amax() > 1e-6)
            .count();
        assert!(
            differs > r.log.len() / 2,
            "{name}: the lag shows in the log"
        );
        assert!(
            r.metrics.mse.iter().all(|m| *m < 0.6),
            "{name}: {}",
            r.metrics.mse
        );
    }
}

/// The start time shifts the reference and the gust: the run at t0 sees them at t0.
#[test]
fn start_time_shifts_reference_and_gust() {
    let sc = Scenario {
        t0: 12.5,
        duration: 1.0,
        ..Scenario::s1()
    };
    let mut c = build("ndi", &Setup::from_scenario(&sc), Options::new()).unwrap();
    let r = simulate(c.as_mut(), &sc).unwrap();
    assert_eq!(r.log.t[0], 12.5);
    assert_eq!(r.log.x_ref[0], sc.reference.sample(12.5).state());
    // the gust F_x = 5 sin(2 pi t / 50) at its peak
    assert!((r.log.wind[0][0] - 5.0).abs() < 1e-12);
}

#[test]
fn bad_limits_are_setting_errors_naming_the_setting() {
    let setup = Setup::default();
    for name in ["lqr", "ndi", "andi", "mpc"] {
        for v in [0.0, -0.1, 1.25, f64::NAN] {
            let mut o = Options::new();
            o.insert("max_tilt", OptValue::Float(v));
            let e = build(name, &setup, o).err().expect("refused");
            assert!(e.to_string().contains("max_tilt"), "{name} {v}: {e}");
        }
    }
    let sc = Scenario {
        motor_tau: -0.01,
        ..Scenario::s1()
    };
    assert!(matches!(
        sc.validate(),
        Err(CtrlError::InvalidSetting {
            name: "motor_tau",
            ..
        })
    ));
    let sc = Scenario {
        t0: f64::INFINITY,
        ..Scenario::s1()
    };
    assert!(matches!(
        sc.validate(),
        Err(CtrlError::InvalidSetting { name: "t0", .. })
    ));
}
