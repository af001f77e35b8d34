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
use quad_ctrl::control::mpc::{Mpc, MpcSettings, SolvePath};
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
}

/// Replay the hard flights through an MPC with `settings` and a Clarabel-only MPC on the
/// same QP, step by step.
fn replay(settings: MpcSettings) -> Vec<Step> {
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
            let (u, allocs) = common::count(|| mpc.control(*t, x).unwrap());
            let ue = exact.control(*t, x).unwrap();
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
                None => ue - hover,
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
            });
        }
    }
    steps
}

/// The steps answered by `path`: each checked (its outcome, no allocation, within 1e-6
/// relative of the exact solution, else of Clarabel); returns them with the worst
/// relative difference.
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
            "{path:?} vs the exact solution: relative {:.2e}",
            s.rel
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
    let steps = replay(MpcSettings {
        horizon: HORIZON,
        ..MpcSettings::default()
    });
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
    let steps = replay(settings);
    let (done, worst) = answers(&steps, SolvePath::InteriorPoint);
    let answered = done.len();
    eprintln!(
        "interior point answered {answered} of {} hard states, worst relative \
         difference to the exact solution (else Clarabel) {worst:.2e}",
        steps.len()
    );
    // the comparison must have been made (a tier that never answers proves nothing)
    assert!(answered >= 3, "the interior point answered {answered}");
}
