//! NDI: closed-loop S1 figures, hover recovery, bad input, and an independent check
//! of the dynamic inversion against the model's own derivative.

use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::sim::scenario::{Scenario, WindSpec};
use quad_ctrl::sim::simulate;
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::prelude::*;
use quad_dyn::{rotation, Hover, Mixer};

fn ndi_for(sc: &Scenario) -> Ndi {
    Ndi::new(
        Quadrotor::new(sc.params).unwrap(),
        sc.reference,
        NdiSettings::default(),
    )
    .unwrap()
}

/// Report Table 5.1 (NDI): per-axis MSE (m^2).
const REPORT_NDI_MSE: [f64; 3] = [0.41897, 0.24065, 0.93252];

#[test]
fn s1_beats_report_table_5_1() {
    let sc = Scenario::s1();
    let mut ndi = ndi_for(&sc);
    let r = simulate(&mut ndi, &sc).unwrap();
    assert!(!r.diverged);
    assert_eq!(r.controller_errors, 0);
    assert_eq!(r.fallbacks, 0);
    assert_eq!(r.log.t.len(), sc.control_steps());
    let mse = r.metrics.mse;
    let m = &r.metrics;
    println!(
        "NDI S1: mse {:.3e} {:.3e} {:.3e} m^2, max error {:.3} {:.3} {:.3} m, rpm {:.0}..{:.0}",
        mse[0],
        mse[1],
        mse[2],
        m.max_error[0],
        m.max_error[1],
        m.max_error[2],
        m.rpm_range.0,
        m.rpm_range.1
    );
    // measured (docs/controllers.md): 2.2e-4, 1.0e-5, 3.6e-5; assert with a 4-5x margin
    let bound = [1e-3, 5e-5, 2e-4];
    for i in 0..3 {
        assert!(
            mse[i] < bound[i],
            "axis {i}: mse {} >= {}",
            mse[i],
            bound[i]
        );
        assert!(mse[i] < REPORT_NDI_MSE[i]);
    }
    // every applied command within the rotor limits and finite
    let (lo, hi) = (
        sc.limits.thrust_min(&sc.params),
        sc.limits.thrust_max(&sc.params),
    );
    assert!(r
        .log
        .u
        .iter()
        .all(|u| u.iter().all(|f| f.is_finite() && *f >= lo && *f <= hi)));
}

#[test]
fn recovers_hover_from_tilted_start() {
    let target = Vector3::new(1.0, -2.0, 3.0);
    let sc = Scenario {
        reference: AnyReference::Hover(Hover::new(target, 0.4).unwrap()),
        wind: WindSpec::None,
        x0: State::from_blocks(
            &Vector3::zeros(),
            &Vector3::new(1.0, 0.5, -1.0),
            &Vector3::new(0.6, -0.5, -0.3),
            &Vector3::new(2.0, -1.0, 1.0),
        ),
        duration: 8.0,
        ..Scenario::s1()
    };
    let mut ndi = ndi_for(&sc);
    let r = simulate(&mut ndi, &sc).unwrap();
    assert!(!r.diverged);
    let xf = r.log.x.last().unwrap();
    assert!((xf.position() - target).norm() < 1e-2, "final {xf:?}");
    assert!(xf.velocity().norm() < 1e-2);
    let e = xf.euler();
    assert!(e[0].abs() < 1e-3 && e[1].abs() < 1e-3 && (e[2] - 0.4).abs() < 1e-3);
    // never below the ground it started 3 m under
    assert!(r.log.x.iter().all(|x| x[2] > -3.0));
}

#[test]
fn non_finite_observation_is_an_error_and_state_survives() {
    let sc = Scenario::s1();
    let mut ndi = ndi_for(&sc);
    let model = Quadrotor::new(sc.params).unwrap();
    let x = State::zeros();
    let u_ok = ndi
        .step(0.0, &Observation::perfect(x, model.hover_input()))
        .unwrap();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in [0, 5, 7, 11] {
            let mut xb = x;
            xb[i] = bad;
            let e = ndi.step(0.02, &Observation::perfect(xb, u_ok));
            assert_eq!(e, Err(CtrlError::NonFiniteObservation { what: "state" }));
        }
        let e = ndi.command(0.02, &x, &Vector3::new(0.0, bad, 0.0));
        assert!(matches!(e, Err(CtrlError::NonFiniteObservation { .. })));
    }
    // the failed steps left no trace: a fresh controller gives the same next command
    let mut fresh = ndi_for(&sc);
    fresh
        .step(0.0, &Observation::perfect(x, model.hover_input()))
        .unwrap();
    let a = ndi.step(0.02, &Observation::perfect(x, u_ok)).unwrap();
    let b = fresh.step(0.02, &Observation::perfect(x, u_ok)).unwrap();
    assert_eq!(a, b);
    assert!(a.iter().all(|f| f.is_finite()));
}

#[test]
fn gimbal_lock_state_gives_finite_fallback() {
    let sc = Scenario::s1();
    let mut ndi = ndi_for(&sc);
    let mut x = State::zeros();
    x[7] = core::f64::consts::FRAC_PI_2; // theta = 90 deg: J(eta) singular
    let u = ndi
        .step(1.0, &Observation::perfect(x, Input::zeros()))
        .unwrap();
    let (lo, hi) = (
        sc.limits.thrust_min(&sc.params),
        sc.limits.thrust_max(&sc.params),
    );
    assert!(u.iter().all(|f| f.is_finite() && *f >= lo && *f <= hi));
    assert_eq!(ndi.fallback_count(), 1);
    assert!(ndi.last_internals().fallback);
}

#[test]
fn settings_are_validated() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let bad = [
        NdiSettings {
            kp: Vector3::new(1.0, -1.0, 1.0),
            ..Default::default()
        },
        NdiSettings {
            ki: Vector3::new(1.0, f64::NAN, 1.0),
            ..Default::default()
        },
        NdiSettings {
            max_tilt: 1.6,
            ..Default::default()
        },
        NdiSettings {
            dt: 0.0,
            ..Default::default()
        },
        NdiSettings {
            min_vertical_force: 0.0,
            ..Default::default()
        },
    ];
    for s in bad {
        assert!(matches!(
            Ndi::new(model, AnyReference::default(), s),
            Err(CtrlError::InvalidSetting { .. })
        ));
    }
    assert!(NdiSettings::default().validate().is_ok());
}

/// Small deterministic pseudo-random generator for test states (no dependency on the
/// crate's RNG choices).
fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// The command `u` must make the model's own `derivative` (computed from the mixer
/// wrench and Newton-Euler terms, without `input_matrix`) produce the pseudo-control
/// `v` on `vz'` and the three Euler accelerations, whenever the allocation did not clamp.
#[test]
fn inversion_realizes_pseudo_control() {
    let p = Params::default();
    let model = Quadrotor::new(p).unwrap();
    let mut seed = 7u64;
    let mut checked = 0;
    for k in 0..200 {
        // states around a hover point, so that the command stays inside the rotor limits
        let pos = Vector3::new(lcg(&mut seed), lcg(&mut seed), 2.0 + lcg(&mut seed));
        let x = State::from_blocks(
            &pos,
            &(Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.05),
            &Vector3::new(
                0.08 * lcg(&mut seed),
                0.08 * lcg(&mut seed),
                3.0 * lcg(&mut seed),
            ),
            &(Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.3),
        );
        let wind = Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.2;
        let target = pos + Vector3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.05;
        let yaw = x[8] + 0.1 * lcg(&mut seed);
        let reference = AnyReference::Hover(Hover::new(target, yaw).unwrap());
        let mut ndi = Ndi::new(model, reference, NdiSettings::default()).unwrap();
        let u = ndi.command(0.1 * k as f64, &x, &wind).unwrap();
        let int = *ndi.last_internals();
        if int.saturated || int.fallback {
            continue;
        }
        checked += 1;
        let dx = model.derivative(&x, &u, &wind);
        let got = Vector4::new(dx[5], dx[9], dx[10], dx[11]);
        let v = int.pseudo_control;
        assert!(
            (got - v).norm() < 1e-9 * (1.0 + v.norm()),
            "state {k}: derivative {got:?} vs pseudo-control {v:?}"
        );
        // and the unclamped allocation reproduces the inversion's wrench
        let mixer = Mixer::new(&p).unwrap();
        assert!((mixer.wrench(&u) - int.wrench_unsat).norm() < 1e-9);
    }
    assert!(checked > 150, "only {checked} unsaturated cases");
}

/// The attitude reference points the body z axis along the commanded force for any yaw
/// (eq. 5.12-5.14 generalized): `R(phi*, theta*, psi*) e3 = F / |F|`.
#[test]
fn attitude_reference_aligns_thrust_with_force() {
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut seed = 11u64;
    for _ in 0..50 {
        let yaw = 3.0 * lcg(&mut seed);
        let target = Vector3::new(3.0 * lcg(&mut seed), 3.0 * lcg(&mut seed), lcg(&mut seed));
        let reference = AnyReference::Hover(Hover::new(target, yaw).unwrap());
        let mut ndi = Ndi::new(model, reference, NdiSettings::default()).unwrap();
        let wind = Vector3::new(lcg(&mut seed), lcg(&mut seed), 0.0) * 3.0;
        ndi.command(0.0, &State::zeros(), &wind).unwrap();
        let int = ndi.last_internals();
        let b = rotation(&int.attitude_ref).column(2).into_owned();
        let f = int.force_des / int.force_des.norm();
        assert!((b - f).norm() < 1e-12, "{b:?} vs {f:?}");
        assert!((int.attitude_ref[2] - yaw).abs() < 1e-15);
        // tilt never beyond the limit
        assert!(f[2] >= NdiSettings::default().max_tilt.cos() - 1e-12);
    }
}
