//! The fast path's interior-point tier (`FastSettings::ipm_max_iter > 0`) against
//! Clarabel on hard closed-loop states, where tilt and rate rows are active.
//!
//! The states come from the envelope study's tumbling and falling corner starts flown
//! by the default MPC; each is then solved by an MPC with the tier on (replayed in
//! order, so its warm starts are the ones it would see) and by a Clarabel-only MPC on
//! the same QP. Whenever the tier answers, its command must equal Clarabel's (tol 1e-11)
//! to 1e-6 relative, and the step must allocate nothing (no Clarabel call).

use quad_ctrl::control::mpc::fast::FastOutcome;
use quad_ctrl::control::mpc::{Mpc, MpcSettings, SolvePath};
use quad_ctrl::sim::simulate;
use quad_ctrl::studies::envelope::{starts, EnvelopeSettings, StartKind};
use quad_ctrl::Controller;
use quad_dyn::{Quadrotor, State};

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

#[test]
fn interior_point_answers_equal_clarabel_and_allocate_nothing() {
    let (model, reference, flights) = hard_states();
    let mut with_ipm = MpcSettings {
        horizon: HORIZON,
        ..MpcSettings::default()
    };
    with_ipm.fast.ipm_max_iter = 60;
    let mut ipm = Mpc::new(model, reference, with_ipm).unwrap();
    let mut exact = Mpc::new(
        model,
        reference,
        MpcSettings {
            fast_path: false,
            ..with_ipm
        },
    )
    .unwrap();
    let hover = model.hover_input();
    let (mut answered, mut states, mut worst) = (0, 0, 0.0_f64);
    let mut counted = 0;
    for flight in &flights {
        counted += ipm.path_counts().interior_point;
        ipm.reset();
        exact.reset();
        for (t, x) in flight {
            let (u, allocs) = common::count(|| ipm.control(*t, x).unwrap());
            let ue = exact.control(*t, x).unwrap();
            assert!(u.iter().all(|v| v.is_finite()));
            states += 1;
            if ipm.last_path() != SolvePath::InteriorPoint {
                continue;
            }
            assert!(matches!(
                ipm.last_fast_outcome(),
                Some(FastOutcome::InteriorPoint { .. })
            ));
            assert_eq!(exact.last_status().as_str(), "solved");
            assert_eq!(allocs, 0, "an interior-point step allocated at t = {t}");
            let rel = (u - ue).amax() / (ue - hover).amax().max(1e-3);
            worst = worst.max(rel);
            assert!(
                rel <= 1e-6,
                "t = {t}: interior point {u:?} vs Clarabel {ue:?} (relative {rel:.2e})"
            );
            answered += 1;
        }
    }
    eprintln!(
        "interior point answered {answered} of {states} hard states, worst relative \
         difference to Clarabel {worst:.2e}"
    );
    counted += ipm.path_counts().interior_point;
    assert_eq!(counted, answered as u64, "path_counts().interior_point");
    // the comparison must have been made (a tier that never answers proves nothing)
    assert!(
        answered >= 3,
        "the interior point answered {answered} of {states}"
    );
}
