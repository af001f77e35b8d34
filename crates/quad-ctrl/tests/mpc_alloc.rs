//! Heap allocations of the MPC step after setup, counted by a global allocator wrapper.
//!
//! Clarabel 0.11.1 makes a small constant number of allocations per `solve` (its timers
//! and info bookkeeping); the test shows that the MPC step makes exactly that many, for
//! every horizon and step, i.e. our own code (reference preview, `q`/`b` update,
//! solution copy, fallback) allocates nothing.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SupportedConeT};
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_dyn::{AnyReference, Figure8, Params, Quadrotor, Reference, State};

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

/// Tests in this file also run one at a time (each measures Clarabel's own constant).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

use common::count;

/// Allocations of one `update_q` + `update_b` + `solve` of a bare Clarabel solver on a
/// tiny unrelated QP (2 variables, one equality, two bounds); with `infeasible`, the
/// bounds exclude the equality (primal infeasible).
fn clarabel_per_solve_on(infeasible: bool) -> u64 {
    let p = CscMatrix::new_from_triplets(2, 2, vec![0, 1], vec![0, 1], vec![1.0, 2.0]);
    let a = CscMatrix::new_from_triplets(
        3,
        2,
        vec![0, 0, 1, 2],
        vec![0, 1, 0, 1],
        vec![1.0, 1.0, 1.0, 1.0],
    );
    let settings = DefaultSettings {
        verbose: false,
        presolve_enable: false,
        ..DefaultSettings::default()
    };
    let cones = [
        SupportedConeT::ZeroConeT(1),
        SupportedConeT::NonnegativeConeT(2),
    ];
    let mut s =
        DefaultSolver::new(&p, &[1.0, -1.0], &a, &[1.0, 2.0, 2.0], &cones, settings).unwrap();
    s.solve();
    let mut counts = Vec::new();
    for k in 0..5 {
        let q = vec![1.0 + k as f64, -1.0];
        let b = if infeasible {
            vec![5.0 + k as f64, 1.0, 1.0]
        } else {
            vec![1.0, 2.0 + k as f64, 2.0]
        };
        let (_, n) = count(|| {
            s.update_q(&q).unwrap();
            s.update_b(&b).unwrap();
            s.solve();
        });
        counts.push(n);
    }
    assert!(counts.windows(2).all(|w| w[0] == w[1]), "{counts:?}");
    if infeasible {
        assert_eq!(
            s.solution.status,
            clarabel::solver::SolverStatus::PrimalInfeasible
        );
    }
    counts[0]
}

fn clarabel_per_solve() -> u64 {
    clarabel_per_solve_on(false)
}

/// Allocations per MPC step along a figure-8 flight (states on the reference, perturbed).
fn mpc_per_step(horizon: usize, state_constraints: bool) -> Vec<u64> {
    let model = Quadrotor::new(Params::default()).unwrap();
    let reference = AnyReference::Figure8(Figure8::default());
    // Clarabel on every step: this test is about the Clarabel path's constant (the
    // fast path's zero is tested in tests/mpc_fastpath.rs).
    let settings = MpcSettings {
        horizon,
        state_constraints,
        fast_path: false,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(model, reference, settings).unwrap();
    let mut out = Vec::new();
    for k in 0..12 {
        let t = 0.5 * k as f64;
        let r = reference.sample(t);
        let mut x = State::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&(r.pos + r.vel * 0.05));
        x.fixed_rows_mut::<3>(3).copy_from(&r.vel);
        x[6] = 0.02 * (k as f64).sin();
        let (u, n) = count(|| mpc.control(t, &x));
        assert!(u.unwrap().iter().all(|v| v.is_finite()));
        if k >= 2 {
            out.push(n);
        }
    }
    out
}

#[test]
fn mpc_step_allocates_only_clarabels_constant() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let per_solve = clarabel_per_solve();
    // A small constant: Clarabel's own bookkeeping.
    assert!(per_solve <= 16, "Clarabel allocates {per_solve} per solve");
    for state_constraints in [false, true] {
        for horizon in [2, 10, 50] {
            let counts = mpc_per_step(horizon, state_constraints);
            assert!(
                counts.iter().all(|&c| c == per_solve),
                "N = {horizon}, state constraints {state_constraints}: {counts:?} vs Clarabel {per_solve}"
            );
        }
    }
}

#[test]
fn fallback_path_allocates_only_clarabels_constant() {
    // Hard vz bound and a state far outside it: infeasible QP, LQR / shifted fallback.
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let per_solve = clarabel_per_solve_on(true);
    let model = Quadrotor::new(Params::default()).unwrap();
    let reference = AnyReference::Figure8(Figure8::default());
    let settings = MpcSettings {
        horizon: 20,
        vz_soft: false,
        fast_path: false,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(model, reference, settings).unwrap();
    // One solved step first (after it, a plan exists for the shifted fallback).
    mpc.control(0.0, &State::zeros()).unwrap();
    let mut x = State::zeros();
    x[5] = 8.0;
    for _ in 0..3 {
        let (u, n) = count(|| mpc.control(1.0, &x));
        assert!(u.unwrap().iter().all(|v| v.is_finite()));
        assert!(mpc.status_counts().fallbacks() > 0);
        assert!(mpc.status_counts().infeasible > 0);
        assert_eq!(
            n, per_solve,
            "fallback step allocated {n}, Clarabel alone {per_solve}"
        );
    }
}

#[test]
fn deadline_and_work_budget_steps_allocate_nothing_of_ours() {
    // A finite deadline and a work budget: Clarabel steps allocate its constant, steps
    // stopped by the budget (no Clarabel solve) allocate nothing.
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let per_solve = clarabel_per_solve();
    let model = Quadrotor::new(Params::default()).unwrap();
    let reference = AnyReference::Figure8(Figure8::default());
    let mut hard = State::zeros();
    hard[2] = -8.0;
    hard[5] = -4.0;
    hard[6] = 0.6;
    hard[9] = 3.0;
    for (deadline, max_work, clarabel_allowed) in
        [(1.0, 0, true), (1.0, 1, false), (1e-9, 0, false)]
    {
        let settings = MpcSettings {
            horizon: 20,
            fast_path: true,
            deadline,
            max_work,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(model, reference, settings).unwrap();
        for k in 0..5 {
            let before = mpc.path_counts().clarabel;
            let (u, n) = count(|| mpc.control(0.02 * k as f64, &hard));
            assert!(u.unwrap().iter().all(|v| v.is_finite()));
            let called = mpc.path_counts().clarabel > before;
            assert!(clarabel_allowed || !called);
            let want = if called { per_solve } else { 0 };
            if k < 2 {
                continue; // Clarabel's first solves allocate its lazily built buffers
            }
            assert_eq!(
                n,
                want,
                "deadline {deadline}, max_work {max_work}, step {k}: {n} allocations ({})",
                mpc.last_status().as_str()
            );
        }
    }
}
