//! The fast path's active-set tiers holding tilt and rate rows, and its interior-point
//! tier (`FastSettings::ipm_max_iter > 0`), against Clarabel on hard closed-loop
//! states, where tilt and rate rows are active.
//!
//! The states come from the envelope study's tumbling and falling corner starts flown
//! by the default MPC; each is then solved by an MPC with the tier on (replayed in
//! order, so its warm starts are the ones it would see) and by a Clarabel-only MPC on
//! the same QP. Whenever a fast tier answers, its command must equal Clarabel's
//! (tol 1e-11) to 1e-6 relative, and the step must allocate nothing (no Clarabel call).

use quad_ctrl::control::mpc::exact::{active_set, solve_on_active_set};
use quad_ctrl::control::mpc::fast::FastOutcome;
use quad_ctrl::control::mpc::{Mpc, MpcSettings, QpData, SolvePath};
use quad_ctrl::sim::simulate;
use quad_ctrl::studies::envelope::{starts, EnvelopeSettings, StartKind};
use quad_ctrl::Controller;
use quad_dyn::{Input, Quadrotor, State};

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

const HORIZON: usize = 30;

/// Closed-loop states `(t, x)` of the default MPC from the hard corner starts.
fn hard_states() -> (Quadrotor, quad_dyn::AnyReference, Vec<Vec<(f64, State)>>) {
    let es = EnvelopeSettings {
        starts: 0,
        ..EnvelopeSettings::default()
    };
    let mut flights = Vec::new();
    let mut model = None;
    for st in starts(&es).iter().filter(|s| {
        matches!(
            s.kind,
            StartKind::Tumbling | StartKind::TumblingMixed | StartKind::AboveFalling
        )
    }) {
        let mut sc = es.scenario(st);
        sc.duration = 0.8;
        let m = Quadrotor::new(sc.params).unwrap();
        let mut mpc = Mpc::new(
            m,
            sc.reference,
            MpcSettings {
                horizon: HORIZON,
                ..MpcSettings::default()
            },
        )
        .unwrap();
        let run = simulate(&mut mpc, &sc).unwrap();
        flights.push(
            run.log
                .t
                .iter()
                .zip(run.log.x.iter())
                .map(|(t, x)| (*t, *x))
                .collect(),
        );
        model = Some(m);
    }
    (model.unwrap(), es.reference, flights)
}

/// One step's record of [`replay`].
struct Step {
    path: SolvePath,
    outcome: Option<FastOutcome>,
    /// Relative difference of the QP's first move to the exact solution on Clarabel's
    /// active set when that is certified (`exact`), else to Clarabel's.
    rel: f64,
    exact: bool,
    allocs: u64,
    /// The fast path's active set holds a tilt or rate row.
    envelope_row_active: bool,
    /// The fast plan's QP cost above Clarabel's, relative to `max(1, |cost|)` (0 where
    /// Clarabel answered).
    cost_excess: f64,
    /// The fast plan's largest QP constraint violation.
    infeasibility: f64,
}

/// Replay the hard flights through an MPC with `settings` and a Clarabel-only MPC on the
/// same QP, step by step; `cold`: the MPC is reset before every state (no warm guess).
fn replay(settings: MpcSettings, cold: bool) -> Vec<Step> {
    let (model, reference, flights) = hard_states();
    let mut mpc = Mpc::new(model, reference, settings).unwrap();
    let mut exact = Mpc::new(
        model,
        reference,
        MpcSettings {
            fast_path: false,
            ..settings
        },
    )
    .unwrap();
    let hover = model.hover_input();
    let mut steps = Vec::new();
    for flight in &flights {
        mpc.reset();
        exact.reset();
        for (t, x) in flight {
            if cold {
                mpc.reset();
            }
            let (u, allocs) = common::count(|| mpc.control(*t, x).unwrap());
            exact.control(*t, x).unwrap();
            assert!(u.iter().all(|v| v.is_finite()));
            assert_eq!(exact.last_status().as_str(), "solved", "t = {t}");
            let du = mpc.qp_move().unwrap() - hover;
            // the exact solution where a fast tier answered (Clarabel's own steps need none)
            let ex = (mpc.last_path() != SolvePath::Clarabel)
                .then(|| {
                    let qp = exact.qp_data();
                    solve_on_active_set(&qp, &active_set(&exact.qp_solution(), qp.n_eq)).unwrap()
                })
                .filter(|ex| ex.certified(1e-7));
            let certified = ex.is_some();
            let du_ref = match ex {
                Some(ex) => Input::from_column_slice(&ex.z[0..4]),
                None => exact.qp_move().unwrap() - hover,
            };
            // the cost of the fast plan in the QP, beside Clarabel's, and its feasibility
            let (cost_excess, infeasibility) = if mpc.last_path() != SolvePath::Clarabel {
                let qp = exact.qp_data();
                let (f_fast, viol) = cost_and_violation(&qp, &fast_plan(&mpc, &qp));
                let (f_exact, _) = cost_and_violation(&qp, exact.qp_solution().x);
                ((f_fast - f_exact) / f_exact.abs().max(1.0), viol)
            } else {
                (0.0, 0.0)
            };
            let fast = mpc.fast_path();
            let envelope_row_active = fast.holds_envelope_row();
            steps.push(Step {
                path: mpc.last_path(),
                outcome: mpc.last_fast_outcome(),
                rel: (du - du_ref).amax() / du_ref.amax().max(1e-3),
                exact: certified,
                allocs,
                envelope_row_active,
                cost_excess,
                infeasibility,
            });
        }
    }
    steps
}

/// The steps answered by `path`: each checked (its outcome, no allocation, within 1e-6
/// relative of the exact solution, else of Clarabel's first move; feasible in the QP and
/// no costlier than Clarabel's plan); returns them with the worst relative difference.
fn answers(steps: &[Step], path: SolvePath) -> (Vec<&Step>, f64) {
    let mut worst = 0.0_f64;
    let answered: Vec<&Step> = steps.iter().filter(|s| s.path == path).collect();
    for s in &answered {
        assert!(
            match path {
                SolvePath::ActiveSet => matches!(s.outcome, Some(FastOutcome::ActiveSet { .. })),
                _ => matches!(s.outcome, Some(FastOutcome::InteriorPoint { .. })),
            },
            "{path:?}: outcome {:?}",
            s.outcome
        );
        assert_eq!(s.allocs, 0, "a {path:?} step allocated");
        assert!(
            s.rel <= 1e-6,
            "{path:?} vs the exact solution: relative {:.2e} ({:?}, exact reference: {})",
            s.rel,
            s.outcome,
            s.exact
        );
        // independent of any active set: the plan is feasible and costs no more than
        // Clarabel's (tol 1e-11)
        assert!(
            s.infeasibility <= 1e-8 && s.cost_excess <= 1e-9,
            "{path:?}: plan infeasible by {:.1e} or costlier than Clarabel's by {:.1e}",
            s.infeasibility,
            s.cost_excess
        );
        worst = worst.max(s.rel);
    }
    (answered, worst)
}

/// The active-set tiers hold every row (rotor boxes, vz, the tilt facets, the rates):
/// on these states, where tilt and rate rows are active, their answers equal Clarabel's
/// to 1e-6 relative without allocating, and some hold a tilt or rate row.
#[test]
fn active_set_answers_with_tilt_and_rate_rows_equal_clarabel() {
    let steps = replay(
        MpcSettings {
            horizon: HORIZON,
            ..MpcSettings::default()
        },
        false,
    );
    let (done, worst) = answers(&steps, SolvePath::ActiveSet);
    let answered = done.len();
    let with_rows = done.iter().filter(|s| s.envelope_row_active).count();
    let tight = done.iter().filter(|s| s.exact).count();
    let clarabel = steps
        .iter()
        .filter(|s| s.path == SolvePath::Clarabel)
        .count();
    eprintln!(
        "active set answered {answered} of {} hard states ({with_rows} with a tilt or rate \
         row active or relaxed; Clarabel {clarabel}), {tight} compared with the exact \
         solution, worst relative difference {worst:.2e}",
        steps.len()
    );
    assert!(
        tight * 10 >= answered * 9,
        "only {tight} of {answered} compared exactly"
    );
    assert!(
        with_rows >= 10,
        "only {with_rows} answers held a tilt or rate row"
    );
}

/// The ADMM predictor classifies every row, the tilt and rate rows too (issue 12; it
/// held the rotor and vz rows only before): every constrained state solved cold and sent
/// straight to the predictor (`max_cold_active = 0`, the MPC reset before each state).
/// An answer certified with no correction on the predictor's guess whose active set holds
/// a tilt or rate row shows the predictor itself put the row there; every answer equals
/// the exact solution to 1e-6 relative without allocating.
#[test]
fn predictor_guesses_holding_tilt_and_rate_rows_certify_exactly() {
    let mut settings = MpcSettings {
        horizon: HORIZON,
        ..MpcSettings::default()
    };
    settings.fast.max_cold_active = 0;
    let steps = replay(settings, true);
    let (done, worst) = answers(&steps, SolvePath::ActiveSet);
    let from_admm = done
        .iter()
        .filter(|s| {
            matches!(s.outcome, Some(FastOutcome::ActiveSet { admm_iterations, .. }) if admm_iterations > 0)
        })
        .count();
    let predicted_rows = done
        .iter()
        .filter(|s| {
            s.envelope_row_active
                && matches!(
                    s.outcome,
                    Some(FastOutcome::ActiveSet { corrections: 0, admm_iterations, .. })
                        if admm_iterations > 0
                )
        })
        .count();
    let tight = done.iter().filter(|s| s.exact).count();
    eprintln!(
        "cold: active set answered {} of {} hard states, {from_admm} from the predictor's \
         guess, {predicted_rows} certified on it unchanged with a tilt or rate row; {tight} \
         compared with the exact solution, worst relative difference {worst:.2e}",
        done.len(),
        steps.len()
    );
    assert!(
        tight * 10 >= done.len() * 9,
        "only {tight} of {} compared exactly",
        done.len()
    );
    assert!(
        predicted_rows >= 10,
        "only {predicted_rows} predictor guesses held a tilt or rate row as certified"
    );
}

/// The interior-point tier (`ipm_max_iter > 0`) on the same states, with the active-set
/// tiers held to one row (so that the tier is what answers): its answers equal
/// Clarabel's to 1e-6 relative without allocating.
#[test]
fn interior_point_answers_equal_clarabel_and_allocate_nothing() {
    let mut settings = MpcSettings {
        horizon: HORIZON,
        ..MpcSettings::default()
    };
    settings.fast.ipm_max_iter = 60;
    settings.fast.max_active = 1;
    settings.fast.max_cold_active = 1;
    settings.fast.admm_max_iter = 0;
    let steps = replay(settings, false);
    let (done, worst) = answers(&steps, SolvePath::InteriorPoint);
    let answered = done.len();
    let polished = done
        .iter()
        .filter(|s| {
            matches!(
                s.outcome,
                Some(FastOutcome::InteriorPoint { polished: true, .. })
            )
        })
        .count();
    let tight = done.iter().filter(|s| s.exact).count();
    eprintln!(
        "interior point answered {answered} of {} hard states ({polished} polished, {tight} \
         compared with the exact solution), worst relative difference to the exact \
         solution (else Clarabel) {worst:.2e}",
        steps.len()
    );
    // the comparison must have been made (a tier that never answers proves nothing),
    // and the polish must be among the answers, compared with the exact solution
    assert!(answered >= 20, "the interior point answered {answered}");
    assert!(polished >= 10, "only {polished} answers were polished");
    assert!(
        tight * 10 >= answered * 9,
        "only {tight} of {answered} compared exactly"
    );
}

/// The fast path's plan as a QP vector: its inputs and states, each soft row's scaled
/// slack `rho * max(0, |c' x| - b)` (the smallest the rows allow).
fn fast_plan(mpc: &Mpc, qp: &QpData<'_>) -> Vec<f64> {
    let l = qp.layout;
    let f = mpc.fast_path();
    let mut z = vec![0.0; l.n];
    for k in 0..l.horizon {
        z[l.u(k)..l.u(k) + 4].copy_from_slice(f.inputs()[k].as_slice());
        z[l.x(k + 1)..l.x(k + 1) + 12].copy_from_slice(f.states()[k + 1].as_slice());
        let mut j = 0;
        for r in l.rows.as_slice() {
            if let Some(rho) = r.rho {
                let v = r.c.dot(&f.states()[k + 1]);
                z[l.slack(k + 1, j)] = rho * (v.abs() - r.bound).max(0.0);
                j += 1;
            }
        }
    }
    z
}

/// The QP's cost `1/2 z' P z + q' z` at `z` (from `P`'s upper triangle) and its largest
/// constraint violation (equality rows in magnitude, inequality rows above their bound).
fn cost_and_violation(qp: &QpData<'_>, z: &[f64]) -> (f64, f64) {
    let mut f = 0.0;
    let p = qp.p;
    for j in 0..p.n {
        for idx in p.colptr[j]..p.colptr[j + 1] {
            let i = p.rowval[idx];
            let v = p.nzval[idx];
            f += if i == j {
                0.5 * v * z[i] * z[i]
            } else {
                v * z[i] * z[j]
            };
        }
    }
    f += qp.q.iter().zip(z).map(|(a, b)| a * b).sum::<f64>();
    let a = qp.a;
    let mut az = vec![0.0; a.m];
    for (j, zj) in z.iter().enumerate().take(a.n) {
        for idx in a.colptr[j]..a.colptr[j + 1] {
            az[a.rowval[idx]] += a.nzval[idx] * zj;
        }
    }
    let mut viol: f64 = 0.0;
    for (r, (v, b)) in az.iter().zip(qp.b).enumerate() {
        let d = v - b;
        viol = viol.max(if r < qp.n_eq { d.abs() } else { d.max(0.0) });
    }
    (f, viol)
}
