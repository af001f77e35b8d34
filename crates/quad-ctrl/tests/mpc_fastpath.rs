//! The MPC with its certified fast path against the exact solution of the same QP:
//! the equality-constrained QP on Clarabel's (tight) active set, solved by a dense KKT
//! system (`mpc::exact`). Whenever the fast path answers, its first move must match that
//! exact solution to 1e-6 relative; whatever path answers, the move meets the rotor
//! bounds exactly.

use proptest::prelude::*;
use quad_ctrl::control::mpc::exact::{active_set, solve_on_active_set};
use quad_ctrl::control::mpc::{Mpc, MpcSettings, SolvePath};
use quad_ctrl::sim::scenario::{Scenario, WindSpec};
use quad_ctrl::sim::simulate;
use quad_dyn::{AnyReference, Figure8, Input, Params, Quadrotor, Reference, State};

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

/// A fast-path MPC and a Clarabel-only one with the same settings.
fn fast_and_exact(reference: AnyReference, settings: MpcSettings) -> (Mpc, Mpc) {
    let m = model();
    let fast = Mpc::new(m, reference, settings).unwrap();
    let exact = Mpc::new(
        m,
        reference,
        MpcSettings {
            fast_path: false,
            ..settings
        },
    )
    .unwrap();
    (fast, exact)
}

fn inf_norm(v: &Input) -> f64 {
    v.amax()
}

/// Step `fast` (fast path on) and `exact_src` (Clarabel only) on the same state; when
/// the fast path answered, compare its first move with the exact solution on Clarabel's
/// active set (1e-6 relative) when that solution passes the dense KKT check, else with
/// Clarabel's own move at its accuracy (1e-4 relative). Returns the path and whether the
/// tight comparison was made.
fn compare(fast: &mut Mpc, exact_src: &mut Mpc, t: f64, x: &State) -> (SolvePath, bool) {
    let m = model();
    let u = fast.control(t, x).unwrap();
    let (lo, hi) = fast.thrust_bounds();
    assert!(
        u.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi),
        "bounds: {u:?}"
    );
    let path = fast.last_path();
    exact_src.control(t, x).unwrap();
    if path == SolvePath::Clarabel {
        return (path, false);
    }
    // the fast path answered, so the QP is feasible and Clarabel solved it
    let u_clarabel = exact_src.qp_move().unwrap_or_else(|| {
        panic!(
            "t {t}: the Clarabel-only MPC failed: {:?} {:?}",
            exact_src.last_status(),
            exact_src.last_solver_status()
        )
    });
    // the QP's move (the applied command realizes it at the real attitude)
    let du = fast.qp_move().unwrap() - m.hover_input();
    let qp = exact_src.qp_data();
    let act = active_set(&exact_src.qp_solution(), qp.n_eq);
    let ex = solve_on_active_set(&qp, &act).unwrap();
    if ex.certified(1e-7) {
        let du_ex = Input::from_column_slice(&ex.z[0..4]);
        let err = inf_norm(&(du - du_ex)) / inf_norm(&du_ex).max(1e-3);
        assert!(
            err < 1e-6,
            "t {t}: {path:?} first move off by {err:e} relative"
        );
        (path, true)
    } else {
        let du_c = u_clarabel - m.hover_input();
        let err = inf_norm(&(du - du_c)) / inf_norm(&du_c).max(1e-3);
        assert!(
            err < 1e-4,
            "t {t}: {path:?} first move off Clarabel's by {err:e} relative"
        );
        (path, false)
    }
}

#[test]
fn closed_loop_states_match_exact_solution() {
    let m = model();
    let sc = Scenario {
        duration: 30.0,
        ..Scenario::s1()
    };
    for state_constraints in [true, false] {
        let settings = MpcSettings {
            horizon: 20,
            state_constraints,
            ..MpcSettings::default()
        };
        let mut recorder = Mpc::new(m, sc.reference, settings).unwrap();
        let run = simulate(&mut recorder, &sc).unwrap();
        assert_eq!(run.fallbacks, 0);
        let counts = recorder.path_counts();
        eprintln!("state constraints {state_constraints}: paths {counts:?}");
        assert!(
            counts.fast_share() > 0.8,
            "fast share {}",
            counts.fast_share()
        );
        assert!(counts.active_set > 0 || !state_constraints);
        // replay the recorded states through a fresh pair (same warm-start history)
        let (mut fast, mut exact) = fast_and_exact(sc.reference, settings);
        let (mut answered, mut tight) = (0, 0);
        for (t, x) in run.log.t.iter().zip(&run.log.x) {
            let (path, exact_compared) = compare(&mut fast, &mut exact, *t, x);
            answered += usize::from(path != SolvePath::Clarabel);
            tight += usize::from(exact_compared);
        }
        eprintln!("answered {answered}, compared at 1e-6 with the exact solution {tight}");
        assert!(answered > run.log.t.len() / 2);
        // the tight comparison must not silently turn into the loose one
        assert!(
            tight * 10 >= answered * 9,
            "only {tight} of {answered} answers compared with a certified exact solution"
        );
    }
}

#[test]
fn same_closed_loop_as_clarabel_only() {
    // The fast path changes who solves, not the answer: the closed loops agree to the
    // accuracy of the solutions (1e-6 relative per move), far below the tracking error.
    let sc = Scenario {
        duration: 20.0,
        wind: WindSpec::Sine,
        ..Scenario::s1()
    };
    let settings = MpcSettings {
        horizon: 20,
        ..MpcSettings::default()
    };
    let (mut a, mut b) = fast_and_exact(sc.reference, settings);
    let ra = simulate(&mut a, &sc).unwrap();
    let rb = simulate(&mut b, &sc).unwrap();
    let mut worst: f64 = 0.0;
    for (xa, xb) in ra.log.x.iter().zip(&rb.log.x) {
        worst = worst.max((xa - xb).amax());
    }
    eprintln!(
        "largest state difference {worst:e}, paths {:?}",
        a.path_counts()
    );
    assert!(worst < 1e-4, "closed loops differ by {worst}");
}

#[test]
fn fast_path_step_is_allocation_free() {
    for offset_free in [false, true] {
        fast_path_steps_allocate_nothing(offset_free);
    }
}

/// 200 steps after 30 s of S1, through `Controller::step` (so the offset-free MPC's UKF
/// runs too): no allocation on the steps the fast path answers.
fn fast_path_steps_allocate_nothing(offset_free: bool) {
    use quad_ctrl::{Controller, Observation};
    let m = model();
    let reference = AnyReference::Figure8(Figure8::default());
    let settings = MpcSettings {
        horizon: 50,
        offset_free,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(m, reference, settings).unwrap();
    // fly 30 s of S1 first (past the climb), then keep flying and count allocations
    let sc = Scenario {
        duration: 30.0,
        ..Scenario::s1()
    };
    let run = simulate(&mut mpc, &sc).unwrap();
    let mut x = *run.log.x.last().unwrap();
    let mut t = 30.0;
    let mut fast_steps = 0;
    let mut alloc_in_fast = 0;
    let mut u = m.hover_input();
    for _ in 0..200 {
        let obs = Observation {
            state: x,
            measurement: x,
            last_input: u,
        };
        let before = common::allocs();
        u = mpc.step(t, &obs).unwrap();
        let used = common::allocs() - before;
        if mpc.last_path() != SolvePath::Clarabel {
            fast_steps += 1;
            alloc_in_fast += used;
        }
        for i in 0..20 {
            let ti = t + 0.001 * i as f64;
            let f = nalgebra::Vector3::new(
                5.0 * (2.0 * std::f64::consts::PI * ti / 50.0).sin(),
                0.0,
                0.0,
            );
            x = quad_dyn::rk4_step(&m, &x, &u, &f, 0.001);
        }
        t += 0.02;
    }
    assert!(
        fast_steps > 150,
        "offset-free {offset_free}: fast path answered only {fast_steps} of 200"
    );
    assert_eq!(
        alloc_in_fast, 0,
        "offset-free {offset_free}: fast-path steps allocated"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn random_states_any_path_within_bounds_and_exact(
        dx in -2.0f64..2.0, dz in -2.0f64..2.0, vx in -3.0f64..3.0, vz in -2.5f64..2.5,
        phi in -0.4f64..0.4, theta in -0.4f64..0.4, t in 0.0f64..60.0, soft in any::<bool>(),
    ) {
        let reference = AnyReference::Figure8(Figure8::default());
        let settings = MpcSettings { horizon: 15, vz_soft: soft, ..MpcSettings::default() };
        let (mut fast, mut exact) = fast_and_exact(reference, settings);
        let r = reference.sample(t);
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&r.pos);
        x[0] += dx;
        x[2] += dz;
        x[3] = vx;
        x[5] = vz;
        x[6] = phi;
        x[7] = theta;
        let _ = compare(&mut fast, &mut exact, t, &x);
    }
}

/// Cold starts answered through the ADMM predictor (forced: no cold guess is tried
/// first, `max_cold_active = 0`) from seeded random states and times, soft and hard vz
/// bound, N = 40: every answer must match the exact solution like any other, and most
/// must come from the predictor.
#[test]
fn admm_guided_cold_starts_match_exact_solution() {
    use quad_ctrl::control::mpc::fast::{FastOutcome, FastSettings};
    use rand::{Rng, SeedableRng};
    let reference = AnyReference::Figure8(Figure8::default());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let (mut cases, mut via_admm, mut tight) = (0, 0, 0);
    for soft in [true, false] {
        // the vz and rotor rows only: the predictor predicts those (tilt and rate rows,
        // when active, send the step to Clarabel)
        let settings = MpcSettings {
            horizon: 40,
            vz_soft: soft,
            tilt_constraints: false,
            rate_constraints: false,
            fast: FastSettings {
                max_cold_active: 0,
                ..FastSettings::default()
            },
            ..MpcSettings::default()
        };
        for _ in 0..8 {
            let t = rng.random_range(0.0..60.0);
            let r = reference.sample(t);
            let mut x = State::zeros();
            x.fixed_rows_mut::<3>(0).copy_from(&r.pos);
            x[0] += rng.random_range(-2.0..2.0);
            x[2] += rng.random_range(-2.0..2.0);
            x[3] = rng.random_range(-2.0..2.0);
            x[5] = rng.random_range(-2.0..2.0);
            x[6] = rng.random_range(-0.3..0.3);
            x[7] = rng.random_range(-0.3..0.3);
            let (mut fast, mut exact) = fast_and_exact(reference, settings);
            let (path, compared) = compare(&mut fast, &mut exact, t, &x);
            cases += 1;
            tight += usize::from(compared);
            if let Some(FastOutcome::ActiveSet {
                admm_iterations, ..
            }) = fast.last_fast_outcome()
            {
                via_admm += usize::from(admm_iterations > 0);
            }
            eprintln!(
                "soft {soft} t {t:.2}: {path:?} {:?}",
                fast.last_fast_outcome()
            );
        }
    }
    eprintln!("{cases} cold starts: {via_admm} certified via ADMM, {tight} compared at 1e-6");
    assert!(via_admm * 2 >= cases, "only {via_admm} of {cases} via ADMM");
    assert!(tight >= via_admm, "answers not compared tightly");
}

/// With a constant external force in the prediction (the offset-free MPC's disturbance
/// model, here set by hand on both controllers), the fast path's answers still match the
/// exact solution of the same QP (Clarabel's active set, dense KKT) on closed-loop S1
/// states of the climb and the figure-8.
#[test]
fn fast_path_with_a_disturbance_matches_exact_solution() {
    let m = model();
    let sc = Scenario {
        duration: 8.0,
        ..Scenario::s1()
    };
    let settings = MpcSettings {
        horizon: 20,
        ..MpcSettings::default()
    };
    let mut recorder = Mpc::new(m, sc.reference, settings).unwrap();
    let run = simulate(&mut recorder, &sc).unwrap();
    let force = nalgebra::Vector3::new(1.5, -0.8, 0.6);
    let (mut fast, mut exact) = fast_and_exact(sc.reference, settings);
    fast.set_disturbance(force).unwrap();
    exact.set_disturbance(force).unwrap();
    assert!(fast
        .set_disturbance(nalgebra::Vector3::new(f64::NAN, 0.0, 0.0))
        .is_err());
    assert_eq!(fast.disturbance(), force);
    let (mut answered, mut tight, mut constrained) = (0, 0, 0);
    for (t, x) in run.log.t.iter().zip(&run.log.x) {
        let (path, compared) = compare(&mut fast, &mut exact, *t, x);
        answered += usize::from(path != SolvePath::Clarabel);
        constrained += usize::from(path == SolvePath::ActiveSet);
        tight += usize::from(compared);
    }
    eprintln!("with a disturbance: answered {answered}, active set {constrained}, tight {tight}");
    assert!(answered > run.log.t.len() / 2);
    assert!(
        constrained > 0,
        "the climb should exercise the active-set path"
    );
    assert!(tight * 10 >= answered * 9);
}
