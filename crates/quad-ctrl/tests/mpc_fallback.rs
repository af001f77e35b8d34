//! The step that runs out of time or work (issue 12, docs/fastpath.md "Deadline"): it
//! applies the better of the previous plan shifted and its own latest iterate, by the
//! QP's objective from its state. Checked against the QP as Clarabel holds it (its
//! matrices `1/2 z' P z + q' z`, its dynamics rows), on both sides of the choice.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus};
use quad_dyn::{Input, Reference, State, NU, NX};

mod hard_start;
use hard_start::{hard_state, mpc, reference};

/// `z' M v` for the upper triangle `M` of a symmetric matrix (CSC).
fn quad_form(p: &CscMatrix<f64>, z: &[f64]) -> f64 {
    let mut s = 0.0;
    for j in 0..p.n {
        for idx in p.colptr[j]..p.colptr[j + 1] {
            let i = p.rowval[idx];
            let v = p.nzval[idx] * z[i] * z[j];
            s += if i == j { v } else { 2.0 * v };
        }
    }
    s
}

/// The MPC's current plan as the QP's variable vector (moves relative to hover, states
/// in the last QP's frame, each soft row's scaled slack at its least value
/// `rho max(0, |c' x| - b)`).
fn plan_vector(m: &Mpc) -> Vec<f64> {
    let qp = m.qp_data();
    let l = qp.layout;
    let hover = m.model().hover_input();
    let frame = m.last_frame();
    let mut z = vec![0.0; l.n];
    for k in 0..l.horizon {
        let u = m.planned_input(k).unwrap() - hover;
        z[l.u(k)..l.u(k) + NU].copy_from_slice(u.as_slice());
        let absolute = m.predicted_state(k + 1).unwrap();
        let mut x = frame.state_in(&absolute);
        if frame.rotate {
            // the plan's yaw is not wrapped (a spinning plan passes pi)
            x[8] = absolute[8] - frame.heading;
        }
        z[l.x(k + 1)..l.x(k + 1) + NX].copy_from_slice(x.as_slice());
        let mut j = 0;
        for row in l.rows.as_slice() {
            if let Some(rho) = row.rho {
                z[l.slack(k + 1, j)] = rho * (row.value(&x).abs() - row.bound).max(0.0);
                j += 1;
            }
        }
    }
    z
}

/// The QP's objective at `z` with its constant restored (`1/2 r' Q r` per predicted step,
/// `1/2 r_N' P r_N` at the end, the references read back from `q`), so that it is the
/// tracking cost the fast path's merit scores.
fn qp_objective(m: &Mpc, z: &[f64]) -> f64 {
    let qp = m.qp_data();
    let l = qp.layout;
    let lin: f64 = qp.q.iter().zip(z).map(|(q, z)| q * z).sum();
    let q_diag = m.settings().q;
    let mut constant = 0.0;
    for k in 1..l.horizon {
        for i in 0..NX {
            if q_diag[i] > 0.0 {
                constant += 0.5 * qp.q[l.x(k) + i].powi(2) / q_diag[i];
            }
        }
    }
    let (p, _) = m.terminal_weight_and_gain();
    let q_n = State::from_column_slice(&qp.q[l.x(l.horizon)..l.x(l.horizon) + NX]);
    let r_n = -(p.cholesky().unwrap().solve(&q_n));
    constant += 0.5 * r_n.dot(&(p * r_n));
    0.5 * quad_form(qp.p, z) + lin + constant
}

/// Largest residual of the QP's equality rows (the dynamics) at `z`.
fn dynamics_residual(m: &Mpc, z: &[f64]) -> f64 {
    let qp = m.qp_data();
    let mut az = vec![0.0; qp.a.m];
    for j in 0..qp.a.n {
        for idx in qp.a.colptr[j]..qp.a.colptr[j + 1] {
            az[qp.a.rowval[idx]] += qp.a.nzval[idx] * z[j];
        }
    }
    (0..qp.n_eq)
        .map(|r| (az[r] - qp.b[r]).abs())
        .fold(0.0, f64::max)
}

fn clamp(m: &Mpc, u: Input) -> Input {
    let (lo, hi) = m.thrust_bounds();
    u.map(|v| v.clamp(lo, hi))
}

#[test]
fn a_stale_plan_loses_to_the_steps_own_iterate_by_the_qps_objective() {
    // The plan certified at hover, shifted, against the first active-set solve at the
    // hard state (a budget of 1 unit pays for it and for no correction).
    for horizon in [30, 100] {
        let mut m = mpc(MpcSettings {
            horizon,
            max_work: 1,
            ..MpcSettings::default()
        });
        m.control(0.0, &reference().sample(0.0).state()).unwrap();
        assert_eq!(m.last_status(), MpcStatus::Solved);
        m.control(0.02, &hard_state()).unwrap();
        assert_eq!(m.last_status(), MpcStatus::WorkBudget);
        let (shifted, iterate) = m.last_fallback_merits().expect("both plans scored");
        assert!(
            iterate.better_than(&shifted),
            "N = {horizon}: {iterate:?} against {shifted:?}"
        );
        assert_eq!(m.status_counts().fallback_iterate, 1);
        assert_eq!(m.status_counts().work_budget, 1);
        // the iterate is now the plan: inside the rotor box, on the QP's dynamics, and
        // its merit is the QP's own objective there
        let (lo, hi) = m.thrust_bounds();
        for k in 0..horizon {
            let u = m.planned_input(k).unwrap();
            assert!(u.iter().all(|v| (lo - 1e-12..=hi + 1e-12).contains(v)));
        }
        assert_eq!(m.qp_move(), Some(clamp(&m, m.planned_input(0).unwrap())));
        let z = plan_vector(&m);
        let res = dynamics_residual(&m, &z);
        assert!(res < 1e-9, "N = {horizon}: dynamics residual {res:e}");
        let j = qp_objective(&m, &z);
        assert!(
            (j - iterate.cost).abs() <= 1e-9 * j.abs().max(1.0),
            "N = {horizon}: QP objective {j} against merit {}",
            iterate.cost
        );
        assert_eq!(iterate.hard_violation, 0.0); // soft rows by default
    }
}

#[test]
fn a_plan_the_vehicle_follows_beats_the_unconstrained_iterate() {
    // Solved at the hard state without limits; the next step, at the state that plan
    // predicted, gets a deadline too short for any active-set solve: its iterate is the
    // unconstrained plan (projected), which breaks the tilt rows; the shifted plan wins.
    let mut m = mpc(MpcSettings {
        horizon: 50,
        ..MpcSettings::default()
    });
    m.control(0.0, &hard_state()).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Solved);
    let next = clamp(&m, m.planned_input(1).unwrap());
    let x1 = m.predicted_state(1).unwrap();
    m.set_deadline(1e-9).unwrap();
    m.control(0.02, &x1).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Deadline);
    let (shifted, iterate) = m.last_fallback_merits().expect("both plans scored");
    assert!(
        shifted.better_than(&iterate),
        "{shifted:?} against {iterate:?}"
    );
    assert_eq!(m.status_counts().fallback_iterate, 0);
    assert_eq!(m.qp_move(), Some(next));
}

#[test]
fn no_scoring_without_a_plan_to_shift_or_on_a_certified_step() {
    // No plan yet: the LQR move (the iterate applied in its place lost tumbling starts of
    // the envelope study, docs/fastpath.md), without scoring.
    let x = hard_state();
    let mut m = mpc(MpcSettings {
        horizon: 30,
        max_work: 1,
        ..MpcSettings::default()
    });
    m.control(0.0, &x).unwrap();
    assert_eq!(m.last_status(), MpcStatus::WorkBudget);
    assert_eq!(m.last_fallback_merits(), None);
    assert_eq!(m.last_command(), m.lqr_move(0.0, &x));
    assert_eq!(m.status_counts().fallback_iterate, 0);
    m.control(0.02, &reference().sample(0.02).state()).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Solved);
    assert_eq!(m.last_fallback_merits(), None);
}
