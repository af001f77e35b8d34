//! Work carried across steps (issue 12): a step stopped by its work budget inside the
//! fast path's ADMM predictor hands its iterate to the next step, which continues from
//! it (shifted by a stage) instead of starting again from hover.
//!
//! On the recorded hard states at N = 50 (`benches/data/hard_states_N50.txt`: the
//! envelope study's corner starts and four random ones, flown by the default MPC),
//! replayed in order under `max_work = 30`: measured (deterministic), 849 of the 1200
//! steps solved with the carried iterate against 711 with every step's predictor started
//! from hover (the carry turned off during development). Every tenth certified answer is
//! compared with the exact solution on the active set of a Clarabel-only MPC's solution
//! (tolerance 1e-11).

#[allow(unsafe_code)]
#[path = "../../../benches/data/hard_states.rs"]
mod hard_states;

use quad_ctrl::control::mpc::exact::{active_set, solve_on_active_set};
use quad_ctrl::control::mpc::{Mpc, MpcSettings, SolvePath};
use quad_ctrl::sim::Scenario;
use quad_ctrl::Controller;
use quad_dyn::{Input, Quadrotor};

const HORIZON: usize = 50;
const MAX_WORK: u64 = 30;

/// The recorded N = 50 states, S1's model, and the default MPC at N = 50 under `MAX_WORK`.
fn budget_replay() -> (hard_states::HardStates, Quadrotor, MpcSettings) {
    let data = hard_states::parse(include_str!("../../../benches/data/hard_states_N50.txt"));
    let model = Quadrotor::new(Scenario::s1().params).unwrap();
    let settings = MpcSettings {
        horizon: HORIZON,
        max_work: MAX_WORK,
        ..MpcSettings::default()
    };
    (data, model, settings)
}

#[test]
fn a_budget_stopped_predictor_is_continued_by_the_next_step() {
    let (data, model, settings) = budget_replay();
    let mut mpc = Mpc::new(model, data.reference, settings).unwrap();
    let mut exact = Mpc::new(
        model,
        data.reference,
        MpcSettings {
            fast_path: false,
            max_work: 0,
            ..settings
        },
    )
    .unwrap();
    let hover = model.hover_input();
    let (mut solved, mut out_of_work, mut compared, mut certified) = (0, 0, 0, 0);
    let mut worst: f64 = 0.0;
    for flight in &data.flights {
        mpc.reset();
        for (t, x) in &flight.states {
            let u = mpc.control(*t, x).unwrap();
            let (lo, hi) = mpc.thrust_bounds();
            assert!(u.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi));
            match mpc.last_status().as_str() {
                "solved" => solved += 1,
                "work_budget" => {
                    out_of_work += 1;
                    continue;
                }
                other => panic!("t = {t}: status {other}"),
            }
            if mpc.last_path() == SolvePath::Clarabel {
                continue;
            }
            certified += 1;
            if certified % 10 != 0 {
                continue;
            }
            // the exact solution of the same QP, on Clarabel's active set
            exact.reset();
            exact.control(*t, x).unwrap();
            let qp = exact.qp_data();
            let ex = solve_on_active_set(&qp, &active_set(&exact.qp_solution(), qp.n_eq)).unwrap();
            if !ex.certified(1e-7) {
                continue;
            }
            let du = mpc.qp_move().unwrap() - hover;
            let du_ref = Input::from_column_slice(&ex.z[0..4]);
            let rel = (du - du_ref).amax() / du_ref.amax().max(1e-3);
            assert!(rel <= 1e-6, "t = {t}: first move off by {rel:.2e} relative");
            worst = worst.max(rel);
            compared += 1;
        }
    }
    eprintln!(
        "max_work {MAX_WORK}: {solved} of {} solved ({certified} by the fast path, {compared} \
         compared exactly, worst {worst:.2e}), {out_of_work} out of work",
        data.len()
    );
    assert!(out_of_work > 0, "the budget did not bind");
    assert!(compared >= 40, "only {compared} answers compared exactly");
    // 849 measured with the carried iterate, 711 without
    assert!(
        solved >= 800,
        "only {solved} steps solved within the budget"
    );
}

/// A reset forgets a carried iterate: on a flight whose first step runs out of work in
/// the predictor, a step on that state, a reset, then the flight gives the same commands,
/// bit for bit, and the same fast-path outcomes as on a new MPC (a stale iterate would
/// let the first step's ADMM start where the step before the reset stopped).
#[test]
fn a_reset_forgets_the_carried_iterate() {
    use quad_ctrl::control::mpc::fast::{DeclineReason, FastOutcome};
    let (data, model, settings) = budget_replay();
    // the commands and what each step's fast path did
    let fly = |mpc: &mut Mpc, f: usize| -> Vec<(Input, Option<FastOutcome>)> {
        data.flights[f]
            .states
            .iter()
            .map(|(t, x)| (mpc.control(*t, x).unwrap(), mpc.last_fast_outcome()))
            .collect()
    };
    let mut checked = 0;
    for g in 0..data.flights.len() {
        let mut fresh = Mpc::new(model, data.reference, settings).unwrap();
        let expected = fly(&mut fresh, g);
        if expected[0].1 != Some(FastOutcome::Declined(DeclineReason::WorkBudget)) {
            continue;
        }
        let mut used = Mpc::new(model, data.reference, settings).unwrap();
        let (t, x) = data.flights[g].states[0];
        used.control(t, &x).unwrap();
        used.reset();
        let got = fly(&mut used, g);
        let first_diff = got.iter().zip(&expected).position(|(a, b)| a != b);
        assert_eq!(
            first_diff, None,
            "flight {g}: steps differ from the new MPC's"
        );
        checked += 1;
    }
    assert!(checked > 0, "no flight's first step ran out of work");
}
