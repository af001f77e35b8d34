//! MPC tests: unconstrained first move = LQR move (DARE gain), constraints respected,
//! soft-constraint behaviour, fallbacks, bad settings, and the first move against the
//! exact solution on Clarabel's active set on recorded closed-loop states.

use nalgebra::{SMatrix, Vector3};
use quad_ctrl::control::mpc::exact::{active_set, solve_on_active_set};
use quad_ctrl::control::mpc::fast::FastSettings;
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus};
use quad_ctrl::linalg::dare;
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_ctrl::{Controller, CtrlError, Observation};
use quad_dyn::{
    discrete_hover_model, AnyReference, Figure8, Hover, Input, Params, Quadrotor, State, NU, NX,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

fn hover_ref(x: f64, y: f64, z: f64) -> AnyReference {
    AnyReference::Hover(Hover::new(Vector3::new(x, y, z), 0.0).unwrap())
}

fn inf_norm(v: &Input) -> f64 {
    v.iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// With no constraint active and a constant reference, the finite-horizon problem with
/// the DARE terminal weight has the LQR move as its first move: u = u_h - K (x - r).
/// K comes from an independent DARE solve on the same discrete model and weights.
#[test]
fn unconstrained_first_move_equals_lqr() {
    let m = model();
    let p = *m.params();
    let target = Vector3::new(1.0, -2.0, 3.0);
    // the QP itself, in inertial axes (the heading frame rotates the small yaw out)
    let s = MpcSettings {
        heading_frame: false,
        ..MpcSettings::default()
    };
    let (ad, bd) = discrete_hover_model(&m, 0.0, s.dt).unwrap();
    let q = SMatrix::<f64, NX, NX>::from_diagonal(&State::from_column_slice(&s.q));
    let r = SMatrix::<f64, NU, NU>::from_diagonal(&Input::from_column_slice(&s.r));
    let k = dare(&ad, &bd, &q, &r).unwrap().k;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for horizon in [1, 5, 30] {
        for state_constraints in [false, true] {
            let settings = MpcSettings {
                horizon,
                state_constraints,
                ..s
            };
            let mut mpc = Mpc::new(m, hover_ref(target.x, target.y, target.z), settings).unwrap();
            let mut checked = 0;
            for _ in 0..10 {
                let mut x = State::zeros();
                for i in 0..NX {
                    x[i] = rng.random_range(-1.0..1.0)
                        * [
                            0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.005, 0.005, 0.005, 0.02, 0.02,
                            0.02,
                        ][i];
                }
                for i in 0..3 {
                    x[i] += target[i];
                }
                let mut xr = State::zeros();
                xr.fixed_rows_mut::<3>(0).copy_from(&target);
                let du_lqr = -k * (x - xr);
                let u_lqr = m.hover_input() + du_lqr;
                // Only states whose LQR move is well inside the rotor box.
                let (lo, hi) = mpc.thrust_bounds();
                if u_lqr.iter().any(|v| *v < lo + 0.05 || *v > hi - 0.05) {
                    continue;
                }
                mpc.control(0.0, &x).unwrap();
                assert_eq!(mpc.last_status(), MpcStatus::Solved);
                let du = mpc.qp_move().unwrap() - m.hover_input();
                let err = inf_norm(&(du - du_lqr)) / inf_norm(&du_lqr).max(1e-3 * p.hover_thrust());
                assert!(
                    err < 1e-6,
                    "N {horizon}: rel err {err:e}, du {du:?} vs {du_lqr:?}"
                );
                checked += 1;
            }
            assert!(checked >= 5);
        }
    }
}

/// A target 30 m away saturates the rotors: the first move is inside the box exactly,
/// some rotor sits at a bound, and the whole plan respects the bounds to 1e-7 N.
#[test]
fn rotor_bounds_respected() {
    let m = model();
    let mut mpc = Mpc::new(m, hover_ref(30.0, 0.0, 30.0), MpcSettings::default()).unwrap();
    let (lo, hi) = mpc.thrust_bounds();
    let hover = m.params().hover_thrust();
    assert!((lo - 0.0625 * hover).abs() < 1e-12 && (hi - 3.0625 * hover).abs() < 1e-12);
    let u = mpc.control(0.0, &State::zeros()).unwrap();
    assert_eq!(mpc.last_status(), MpcStatus::Solved);
    assert!(u.iter().all(|v| *v >= lo && *v <= hi), "{u:?}");
    assert!(
        u.iter()
            .any(|v| (*v - hi).abs() < 1e-6 || (*v - lo).abs() < 1e-6),
        "{u:?}"
    );
    for k in 0..50 {
        let uk = mpc.planned_input(k).unwrap();
        assert!(
            uk.iter().all(|v| *v >= lo - 1e-7 && *v <= hi + 1e-7),
            "k {k}: {uk:?}"
        );
    }
}

/// Hard vz bound: a climb of 40 m is planned within |vz| <= 1.5 m/s at every step.
/// Without the bound the same plan climbs faster (so the bound is active).
#[test]
fn hard_vz_bound_respected_in_prediction() {
    let m = model();
    let hard = MpcSettings {
        vz_soft: false,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(m, hover_ref(0.0, 0.0, 40.0), hard).unwrap();
    let mut free = Mpc::new(m, hover_ref(0.0, 0.0, 40.0), MpcSettings::control_only()).unwrap();
    let x = State::zeros();
    mpc.control(0.0, &x).unwrap();
    free.control(0.0, &x).unwrap();
    assert_eq!(mpc.last_status(), MpcStatus::Solved);
    let mut vmax_free: f64 = 0.0;
    for k in 1..=50 {
        let vz = mpc.predicted_state(k).unwrap()[5];
        assert!(vz.abs() <= 1.5 + 1e-7, "k {k}: vz {vz}");
        vmax_free = vmax_free.max(free.predicted_state(k).unwrap()[5].abs());
    }
    assert!(
        vmax_free > 1.6,
        "the bound is not active: free max vz {vmax_free}"
    );
}

/// Exact penalty: when the hard problem is feasible, the soft one returns its solution
/// (same first move), and the slack is zero.
#[test]
fn soft_equals_hard_when_feasible() {
    let m = model();
    let reference = hover_ref(0.0, 0.0, 40.0);
    let mut hard = Mpc::new(
        m,
        reference,
        MpcSettings {
            vz_soft: false,
            ..MpcSettings::default()
        },
    )
    .unwrap();
    let mut soft = Mpc::new(m, reference, MpcSettings::default()).unwrap();
    for vz in [0.0, 1.0, 1.4] {
        let mut x = State::zeros();
        x[5] = vz;
        let uh = hard.control(0.0, &x).unwrap();
        let us = soft.control(0.0, &x).unwrap();
        assert_eq!(hard.last_status(), MpcStatus::Solved);
        assert_eq!(soft.last_status(), MpcStatus::Solved);
        let du = uh - m.hover_input();
        let err = inf_norm(&(us - uh)) / inf_norm(&du).max(1e-3);
        assert!(err < 1e-6, "vz {vz}: soft {us:?} hard {uh:?} rel {err:e}");
        let qp = soft.qp_data();
        let sol = soft.qp_solution();
        for k in 1..=qp.layout.horizon {
            assert!(sol.x[qp.layout.sigma(k)].abs() < 1e-6);
        }
    }
}

/// The current vz outside the box: the soft QP stays feasible, solves, and its plan
/// brings vz back into the box (first predicted step cannot be inside already, the
/// exact penalty makes the violation decrease as fast as the rotors allow). The hard QP
/// is infeasible: the fallback (LQR, no plan yet) applies, finite and within the limits.
#[test]
fn vz_outside_box_soft_feasible_hard_falls_back() {
    let m = model();
    let reference = hover_ref(0.0, 0.0, 0.0);
    let mut x = State::zeros();
    x[5] = 4.0;
    let mut soft = Mpc::new(m, reference, MpcSettings::default()).unwrap();
    let u = soft.control(0.0, &x).unwrap();
    assert_eq!(soft.last_status(), MpcStatus::Solved);
    assert!(u.iter().all(|v| v.is_finite()));
    let vz: Vec<f64> = (1..=50)
        .map(|k| soft.predicted_state(k).unwrap()[5])
        .collect();
    assert!(vz[0] > 1.5 && vz[0] < 4.0, "{vz:?}");
    assert!(vz
        .windows(2)
        .take_while(|w| w[0] > 1.5)
        .all(|w| w[1] < w[0]));
    assert!(vz.iter().skip(20).all(|v| v.abs() <= 1.5 + 1e-6), "{vz:?}");

    let mut hard = Mpc::new(
        m,
        reference,
        MpcSettings {
            vz_soft: false,
            ..MpcSettings::default()
        },
    )
    .unwrap();
    let u = hard.control(0.0, &x).unwrap();
    assert_eq!(hard.last_status(), MpcStatus::FallbackLqr);
    assert_eq!(hard.status_counts().infeasible, 1);
    assert_eq!(hard.fallback_count(), 1);
    let (lo, hi) = hard.thrust_bounds();
    assert!(u.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi));
    assert_eq!(u, hard.lqr_move(0.0, &x));
}

/// After a solved step, a failed one applies move 1 of the previous plan.
#[test]
fn failed_solve_applies_shifted_plan() {
    let m = model();
    let mut mpc = Mpc::new(
        m,
        hover_ref(0.0, 0.0, 5.0),
        MpcSettings {
            vz_soft: false,
            fast_path: false, // the Clarabel path's failure handling
            ..MpcSettings::default()
        },
    )
    .unwrap();
    mpc.control(0.0, &State::zeros()).unwrap();
    assert_eq!(mpc.last_status(), MpcStatus::Solved);
    let plan1 = mpc.planned_input(1).unwrap();
    let plan2 = mpc.planned_input(2).unwrap();
    let mut bad = State::zeros();
    bad[5] = -6.0;
    let u1 = mpc.control(0.02, &bad).unwrap();
    assert_eq!(mpc.last_status(), MpcStatus::FallbackShifted);
    let u2 = mpc.control(0.04, &bad).unwrap();
    assert_eq!(mpc.last_status(), MpcStatus::FallbackShifted);
    assert!(inf_norm(&(u1 - plan1)) < 1e-7 && inf_norm(&(u2 - plan2)) < 1e-7);
    let c = mpc.status_counts();
    assert_eq!(
        (c.solved, c.fallback_shifted, c.fallback_lqr, c.infeasible),
        (1, 2, 0, 2)
    );
    assert_eq!(mpc.last_status().as_str(), "fallback_shifted");
    mpc.reset();
    assert_eq!(mpc.status_counts().steps(), 0);
    assert_eq!(mpc.last_status(), MpcStatus::NotRun);
}

#[test]
fn iteration_limit_falls_back_to_lqr() {
    let m = model();
    let s = MpcSettings {
        max_iter: 1,
        fast_path: false, // the Clarabel path's failure handling
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(m, AnyReference::Figure8(Figure8::default()), s).unwrap();
    let x = State::zeros();
    for k in 0..3 {
        let u = mpc
            .step(k as f64 * 0.02, &Observation::perfect(x, m.hover_input()))
            .unwrap();
        assert!(u.iter().all(|v| v.is_finite()));
        assert_eq!(mpc.last_status(), MpcStatus::FallbackLqr);
    }
    assert_eq!(mpc.status_counts().max_iterations, 3);
    assert_eq!(mpc.fallback_count(), 3);
}

#[test]
fn bad_settings_and_observations_rejected() {
    let m = model();
    let r = AnyReference::Figure8(Figure8::default());
    let d = MpcSettings::default();
    let mut q_nan = d.q;
    q_nan[3] = f64::NAN;
    let mut q_neg = d.q;
    q_neg[0] = -1.0;
    let mut r_zero = d.r;
    r_zero[2] = 0.0;
    let mut r_inf = d.r;
    r_inf[0] = f64::INFINITY;
    let cases: Vec<(&str, MpcSettings)> = vec![
        ("horizon", MpcSettings { horizon: 0, ..d }),
        ("dt", MpcSettings { dt: 0.0, ..d }),
        ("dt", MpcSettings { dt: -0.02, ..d }),
        ("dt", MpcSettings { dt: f64::NAN, ..d }),
        ("q", MpcSettings { q: q_nan, ..d }),
        ("q", MpcSettings { q: q_neg, ..d }),
        ("r", MpcSettings { r: r_zero, ..d }),
        ("r", MpcSettings { r: r_inf, ..d }),
        ("vz_max", MpcSettings { vz_max: 0.0, ..d }),
        (
            "soft_penalty",
            MpcSettings {
                soft_penalty: -1.0,
                ..d
            },
        ),
        ("tol", MpcSettings { tol: 0.0, ..d }),
        ("max_iter", MpcSettings { max_iter: 0, ..d }),
        (
            "deadline",
            MpcSettings {
                deadline: f64::NAN,
                ..d
            },
        ),
        (
            "deadline",
            MpcSettings {
                deadline: -1e-3,
                ..d
            },
        ),
        ("deadline", MpcSettings { deadline: 0.0, ..d }),
        (
            "max_work",
            MpcSettings {
                max_work: u64::MAX,
                ..d
            },
        ),
        (
            "fast.admm_sigma",
            MpcSettings {
                fast: FastSettings {
                    admm_sigma: 0.0,
                    ..d.fast
                },
                ..d
            },
        ),
        (
            "fast.admm_sigma",
            MpcSettings {
                fast: FastSettings {
                    admm_sigma: f64::INFINITY,
                    ..d.fast
                },
                ..d
            },
        ),
    ];
    for (name, s) in cases {
        match Mpc::new(m, r, s) {
            Err(CtrlError::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected InvalidSetting, got {other:?}"),
        }
    }
    let bad_limits = MpcSettings {
        limits: quad_dyn::RotorLimits {
            min_speed_ratio: 1.5,
            max_speed_ratio: 1.0,
        },
        ..d
    };
    assert!(Mpc::new(m, r, bad_limits).is_err());

    let mut mpc = Mpc::new(m, r, MpcSettings { horizon: 5, ..d }).unwrap();
    let mut x = State::zeros();
    x[7] = f64::NAN;
    assert_eq!(
        mpc.step(0.0, &Observation::perfect(x, m.hover_input())),
        Err(CtrlError::NonFiniteObservation { what: "state" })
    );
    assert!(mpc.control(f64::INFINITY, &State::zeros()).is_err());
    assert_eq!(mpc.status_counts().steps(), 0);
    assert_eq!(mpc.name(), "mpc");
}

/// The first move against the exact solution of the equality-constrained QP on
/// Clarabel's active set (dense KKT, `mpc::exact`), on states recorded from a closed-loop
/// figure-8 run in wind (first 20 s: the climb, where the vz bound and the rotor bounds
/// are active, and the start of the figure-8). Every active set must be certified
/// optimal (KKT within 1e-7) and the first move within 1e-6 relative.
#[test]
fn first_move_matches_exact_active_set_solution() {
    let m = model();
    let sc = Scenario {
        duration: 20.0,
        ..Scenario::s1()
    };
    for state_constraints in [true, false] {
        // Clarabel on every step: this test is about its accuracy (the fast path is
        // checked against the same exact solution in tests/mpc_fastpath.rs)
        let settings = MpcSettings {
            horizon: 20,
            state_constraints,
            fast_path: false,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(m, sc.reference, settings).unwrap();
        let run = simulate(&mut mpc, &sc).unwrap();
        assert_eq!(run.fallbacks, 0);
        let mut active_steps = 0;
        let mut checked = 0;
        for (i, (t, x)) in run.log.t.iter().zip(&run.log.x).enumerate() {
            // Every step of the climb (bounds active), every 10th afterwards.
            if *t > 4.0 && i % 10 != 0 {
                continue;
            }
            checked += 1;
            mpc.control(*t, x).unwrap();
            let u = mpc.qp_move().unwrap();
            let qp = mpc.qp_data();
            let act = active_set(&mpc.qp_solution(), qp.n_eq);
            let l = qp.layout;
            if act
                .iter()
                .any(|&r| !(l.soft() && r >= l.vz_row && (r - l.vz_row) % 3 == 2))
            {
                active_steps += 1;
            }
            let ex = solve_on_active_set(&qp, &act).unwrap();
            assert!(
                ex.certified(1e-7),
                "t {t}: {} {}",
                ex.min_multiplier,
                ex.max_violation
            );
            let du_ex = Input::from_column_slice(&ex.z[0..4]);
            let du = u - m.hover_input();
            let err = inf_norm(&(du - du_ex)) / inf_norm(&du_ex).max(1e-3);
            assert!(err < 1e-6, "t {t}: rel err {err:e}");
        }
        eprintln!("state constraints {state_constraints}: {checked} states, {active_steps} with an active bound");
        assert!(
            active_steps >= 3,
            "too few constrained states: {active_steps}"
        );
    }
}

/// Scenario S1 at N = 50, both report configurations, against the report's tables.
/// Slow in the test profile (two 100 s runs); run with
/// `cargo test --release -p quad-ctrl --test mpc -- --ignored`.
#[test]
#[ignore]
fn s1_targets_at_horizon_50() {
    let m = model();
    let sc = Scenario::s1();
    // (state constraints, report MSE x, y, z)
    for (state_constraints, report) in [(false, [1.85, 1.42, 0.107]), (true, [2.80, 2.12, 0.236])] {
        let settings = MpcSettings {
            state_constraints,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(m, sc.reference, settings).unwrap();
        let run = simulate(&mut mpc, &sc).unwrap();
        let mt = run.metrics;
        eprintln!(
            "state constraints {state_constraints}: MSE {:?}, max |vz| {:.3}, step max {:.2} ms, fallbacks {}",
            mt.mse.as_slice(),
            mt.max_abs_vz,
            mt.compute_max * 1e3,
            run.fallbacks
        );
        assert!(!run.diverged);
        assert_eq!(run.fallbacks, 0);
        for (i, limit) in report.iter().enumerate() {
            assert!(mt.mse[i] < *limit, "axis {i}: {} vs {limit}", mt.mse[i]);
        }
        if state_constraints {
            assert!(mt.max_abs_vz <= 1.55, "max |vz| {}", mt.max_abs_vz);
        }
    }
}

/// Offset-free MPC on S1: the UKF's force estimate in the prediction removes most of the
/// x error, which without it is the uncompensated sine wind (F_x = 5 sin(2 pi t / 50) N);
/// the estimate tracks the true force, no fallback, and a reset forgets it.
#[test]
fn offset_free_mpc_removes_the_wind_offset_on_s1() {
    let m = Quadrotor::new(Params::default()).unwrap();
    let sc = Scenario::s1();
    let base = MpcSettings {
        horizon: 20,
        ..MpcSettings::default()
    };
    let mut plain = Mpc::new(m, sc.reference, base).unwrap();
    let plain_run = simulate(&mut plain, &sc).unwrap();
    let mut of = Mpc::new(
        m,
        sc.reference,
        MpcSettings {
            offset_free: true,
            ..base
        },
    )
    .unwrap();
    let run = simulate(&mut of, &sc).unwrap();
    let (mx, mx0) = (run.metrics.mse[0], plain_run.metrics.mse[0]);
    eprintln!(
        "MSE x: offset-free {mx:.4} plain {mx0:.4}; y {:.4} / {:.4}; z {:.4} / {:.4}; wind RMS err {:?}",
        run.metrics.mse[1],
        plain_run.metrics.mse[1],
        run.metrics.mse[2],
        plain_run.metrics.mse[2],
        run.metrics.wind_est_rms
    );
    assert_eq!(run.fallbacks, 0);
    assert_eq!(of.estimator_failures(), 0);
    assert!(mx < 0.2 * mx0, "offset-free MSE x {mx} vs {mx0}");
    let werr = run
        .metrics
        .wind_est_rms
        .expect("the offset-free MPC estimates wind");
    assert!(werr < 0.3, "wind estimate RMS error {werr} N");
    assert!(of.wind_estimate().is_some() && plain.wind_estimate().is_none());
    of.reset();
    assert_eq!(of.disturbance(), Vector3::zeros());
}

/// The applied command realizes the QP's move at the real attitude: without the envelope
/// corrections it is the QP's move exactly; with them (the default), at a tilted and
/// rotating state, the forward model gives the Euler accelerations and the vertical
/// acceleration that the QP's move gives in the hover model.
#[test]
fn applied_command_realizes_the_qp_move() {
    let m = model();
    let p = m.params();
    // the largest of a few scalings of a tilted, rotating state whose command stays
    // inside the rotor box (the checks are about the realization, not the clamping)
    let mut checked = false;
    for scale in [1.0, 0.5, 0.25, 0.1] {
        let mut x = State::zeros();
        x[2] = 10.0;
        x[6] = 0.2 * scale;
        x[7] = -0.15 * scale;
        x[9] = 0.1 * scale;
        x[10] = -0.1 * scale;
        x[11] = 0.05 * scale;
        let plain = MpcSettings {
            exact_attitude: false,
            tilt_compensation: false,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(m, hover_ref(0.0, 0.0, 10.0), plain).unwrap();
        let u = mpc.control(0.0, &x).unwrap();
        assert_eq!(u, mpc.qp_move().unwrap());
        let mut mpc = Mpc::new(m, hover_ref(0.0, 0.0, 10.0), MpcSettings::default()).unwrap();
        let u = mpc.control(0.0, &x).unwrap();
        let (lo, hi) = mpc.thrust_bounds();
        if !u.iter().all(|f| *f > lo + 1e-6 && *f < hi - 1e-6) {
            continue;
        }
        let q = mpc.qp_move().unwrap();
        let wq = m.mixer().wrench(&q);
        let want_etadd = nalgebra::Vector3::new(wq[1] / p.ix, wq[2] / p.iy, wq[3] / p.iz);
        let zero = nalgebra::Vector3::zeros();
        let dx = m.derivative(&x, &u, &zero);
        assert!(
            (dx.fixed_rows::<3>(9) - want_etadd).norm() < 1e-9 * want_etadd.norm().max(1.0),
            "{} vs {want_etadd}",
            dx.fixed_rows::<3>(9)
        );
        let want_az = wq[0] / p.mass - p.g;
        assert!((dx[5] - want_az).abs() < 1e-9, "{} vs {want_az}", dx[5]);
        // and the QP's move applied as it is would have missed them
        let dq = m.derivative(&x, &q, &zero);
        assert!((dq.fixed_rows::<3>(9) - want_etadd).norm() > 1e-6 * want_etadd.norm());
        assert!((dq[5] - want_az).abs() > 1e-6);
        checked = true;
        break;
    }
    assert!(checked, "no scaling kept the command inside the box");
}
