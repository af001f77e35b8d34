//! The MPC fast path against an independent solve of the same QP: a condensed dense QP
//! (inputs and slacks only) built from scratch and solved by Clarabel at tight
//! tolerances (`common/qp_reference.rs`). The fast path must match it to 1e-6 relative or
//! decline.
#![allow(clippy::needless_range_loop)]

use proptest::prelude::*;
use quad_ctrl::control::mpc::fast::{FastMpc, FastOutcome, FastSettings, VzBound};
use quad_dyn::{Figure8, Input, Reference, State};

mod common;
#[path = "common/qp_reference.rs"]
mod qp_reference;
use qp_reference::*;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

#[test]
fn unconstrained_near_hover_equals_lqr() {
    let s = setup();
    let mut fp = fast(
        &s,
        30,
        VzBound::Soft {
            vz_max: 1.5,
            rho: 1e4,
        },
    );
    let mut x0 = State::zeros();
    x0[0] = 0.05;
    x0[4] = 0.1;
    let refs = vec![State::zeros(); 30];
    fp.refs_mut().copy_from_slice(&refs);
    assert_eq!(fp.solve(&x0), FastOutcome::Unconstrained);
    // first move equals the LQR move -K x0 (terminal cost is the DARE solution)
    let lqr = -(fp.gain() * x0);
    assert!((fp.inputs()[0] - lqr).amax() < 1e-10 * lqr.amax().max(1.0));
    check(
        &s,
        &mut fp,
        &x0,
        &refs,
        VzBound::Soft {
            vz_max: 1.5,
            rho: 1e4,
        },
    )
    .unwrap();
}

#[test]
fn aggressive_starts_match_reference_or_decline() {
    let s = setup();
    for vz in [
        VzBound::None,
        VzBound::Soft {
            vz_max: 1.5,
            rho: 1e4,
        },
        VzBound::Soft {
            vz_max: 1.5,
            rho: 5.0,
        },
        VzBound::Hard { vz_max: 1.5 },
    ] {
        let mut answered = 0;
        let mut constrained = 0;
        for case in 0..12 {
            let mut fp = fast(&s, 25, vz);
            let c = case as f64;
            let r0 = Figure8::default().sample(0.5 * c);
            let mut x0 = State::zeros();
            x0.fixed_rows_mut::<3>(0).copy_from(&r0.pos);
            x0.fixed_rows_mut::<3>(3).copy_from(&r0.vel);
            // from mild to aggressive: position, altitude, climb rate and roll offsets
            let scale = 0.02 * c;
            x0[0] += scale * (c - 6.0);
            x0[2] += -0.3 * scale * c;
            x0[5] = if case % 3 == 0 {
                1.4
            } else {
                x0[5] - scale * c
            };
            x0[6] = 0.05 * scale * (c - 5.0);
            let refs = figure8_refs(0.5 * c, 25);
            if let Some(out) = check(&s, &mut fp, &x0, &refs, vz) {
                answered += 1;
                if matches!(out, FastOutcome::ActiveSet { .. }) {
                    constrained += 1;
                }
            }
        }
        eprintln!("{vz:?}: answered {answered} / 12, with active constraints {constrained}");
        // every answer was checked against the reference above. Most cases must be
        // answered: the aggressive ones are cold starts with many active bounds, which the
        // ADMM predictor makes certifiable (measured 9 / 10 / 12 / 10 of 12 for the four
        // configurations; with the predictor off the soft rho = 1e4 configuration
        // answered only its 2 mild starts)
        assert!(
            answered >= 8,
            "{vz:?}: fast path answered only {answered} of 12"
        );
    }
}

#[test]
fn warm_started_sequence_along_the_figure8_climb() {
    // the climb (vz_ref = 2 m/s at t = 0) makes the vz bound active over the horizon
    let s = setup();
    let vz = VzBound::Soft {
        vz_max: 1.5,
        rho: 1e4,
    };
    let n = 20;
    let mut fp = fast(&s, n, vz);
    let mut x = State::zeros();
    let mut answered = 0;
    let mut active = 0;
    for step in 0..60 {
        let t = 0.02 * step as f64;
        let refs = figure8_refs(t, n);
        let out = check(&s, &mut fp, &x, &refs, vz);
        if let Some(o) = out {
            answered += 1;
            if matches!(o, FastOutcome::ActiveSet { .. }) {
                active += 1;
            }
            // apply the move on the linear model
            x = s.a * x + s.b * fp.inputs()[0];
        } else {
            // use the reference solution's move and hand its active set to the fast path,
            // as the MPC does with Clarabel's
            let (plan, _) = reference_solve(&s, n, &x, &refs, vz);
            hand_over(&s, &mut fp, &x, &plan, n);
            x = s.a * x + s.b * Input::from_column_slice(&plan.as_slice()[..4]);
        }
    }
    eprintln!("climb: answered {answered} / 60, active-set certificates {active}");
    assert!(active > 0, "the climb should exercise the active-set path");
    assert!(answered >= 40);
}

#[test]
fn solve_is_allocation_free() {
    let s = setup();
    let n = 50;
    let mut fp = fast(&s, n, S1_VZ);
    let refs = figure8_refs(0.0, n);
    let mut x = State::zeros();
    x[5] = 1.2;
    fp.refs_mut().copy_from_slice(&refs);
    let _ = fp.solve(&x);
    for step in 0..50 {
        // the references are built with a Vec here, outside the measured solve
        let refs = figure8_refs(0.02 * step as f64, n);
        fp.refs_mut().copy_from_slice(&refs);
        let (_, used) = common::count(|| fp.solve(&x));
        assert_eq!(used, 0, "fast path allocated");
        x = s.a * x + s.b * fp.inputs()[0];
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn random_states_match_or_decline(
        px in -3.0f64..3.0, pz in -3.0f64..3.0, vx in -2.0f64..2.0, vz0 in -2.0f64..2.0,
        phi in -0.3f64..0.3, theta in -0.3f64..0.3, t in 0.0f64..40.0,
    ) {
        let s = setup();
        let vz = VzBound::Soft { vz_max: 1.5, rho: 1e4 };
        let mut fp = fast(&s, 15, vz);
        let mut x0 = State::zeros();
        let r0 = Figure8::default().sample(t);
        x0[0] = r0.pos[0] + px;
        x0[1] = r0.pos[1];
        x0[2] = r0.pos[2] + pz;
        x0[3] = vx;
        x0[5] = vz0;
        x0[6] = phi;
        x0[7] = theta;
        let refs = figure8_refs(t, 15);
        let _ = check(&s, &mut fp, &x0, &refs, vz);
    }
}

/// The MPC's default state rows (soft vz, the tilt octagon, the rate bounds; or, without
/// the report's vz bound, the envelope's vz bound) on tilted, spinning, displaced starts:
/// the active-set tiers hold the tilt and rate rows, and every answer matches the dense
/// reference built here from each row's `c`. Six warm-started steps per start (the
/// reference's active set handed over when the fast path declines, as the MPC hands over
/// Clarabel's); some answers must hold such a row.
#[test]
fn tilt_and_rate_rows_match_reference_on_tilted_spinning_starts() {
    use quad_ctrl::control::mpc::MpcSettings;
    use rand::{Rng, SeedableRng};
    let s = setup();
    let n = 20;
    let (mut answered, mut with_rows, mut cases) = (0, 0, 0);
    for state_constraints in [true, false] {
        let rows = MpcSettings {
            state_constraints,
            ..MpcSettings::default()
        }
        .state_rows();
        assert!(rows.len() >= 7);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..8 {
            let mut fp = FastMpc::new(
                &s.design,
                &s.q,
                &s.r,
                n,
                s.du_lo,
                s.du_hi,
                &rows,
                FastSettings::default(),
            )
            .unwrap();
            let t = rng.random_range(0.0..40.0);
            let r0 = Figure8::default().sample(t);
            let mut x0 = State::zeros();
            for i in 0..3 {
                x0[i] = r0.pos[i] + rng.random_range(-3.0..3.0);
                x0[3 + i] = r0.vel[i] + rng.random_range(-2.0..2.0);
            }
            x0[6] = rng.random_range(-0.9..0.9);
            x0[7] = rng.random_range(-0.9..0.9);
            x0[8] = rng.random_range(-1.0..1.0);
            for i in 9..12 {
                x0[i] = rng.random_range(-4.0..4.0);
            }
            // six steps of a warm-started sequence, as in the MPC: when the fast path
            // declines, the reference's move is applied and its active set handed over
            let mut x = x0;
            for step in 0..6 {
                let tk = t + 0.02 * step as f64;
                let refs = figure8_refs(tk, n);
                if check_rows(&s, &mut fp, &x, &refs, &rows).is_some() {
                    answered += 1;
                    let held = fp.holds_envelope_row();
                    with_rows += usize::from(held);
                    x = s.a * x + s.b * fp.inputs()[0];
                } else {
                    let (plan, _) = reference_solve_rows(&s, n, &x, &refs, &rows);
                    hand_over_rows(&s, &mut fp, &x, &plan, n, &rows);
                    x = s.a * x + s.b * Input::from_column_slice(&plan.as_slice()[..4]);
                }
                cases += 1;
            }
        }
    }
    eprintln!("{answered} of {cases} answered, {with_rows} holding a tilt or rate row");
    // measured (seeded, deterministic): 21 of 96 answered, 9 holding a tilt or rate row;
    // the rest decline (the corrections do not settle on these starts) and are counted
    // as the reference's steps
    assert!(
        answered >= 15 && with_rows >= 6,
        "only {answered} answers, {with_rows} holding a tilt or rate row"
    );
}

/// The first step of S1 (at rest, the reference climbing away): about a hundred bounds are
/// active at N = 100, too many for a cold primal-dual active-set start. The ADMM predictor
/// supplies the guess; the answer must still match the independent dense solve, and with
/// the predictor off the path must decline instead.
#[test]
fn cold_start_with_many_active_bounds_is_certified_via_admm() {
    let s = setup();
    let n = 100;
    let vz = S1_VZ;
    let x0 = State::zeros();
    let refs = figure8_refs(0.0, n);
    let mut fp = fast(&s, n, vz);
    let out = check(&s, &mut fp, &x0, &refs, vz).expect("fast path declined the cold start");
    match out {
        FastOutcome::ActiveSet {
            active,
            admm_iterations,
            ..
        } => {
            eprintln!("cold start: {out:?}");
            assert!(active > 50, "expected a large active set, got {active}");
            assert!(admm_iterations > 0, "the guess did not come from ADMM");
        }
        other => panic!("expected an active-set answer, got {other:?}"),
    }
    let mut off = fast_with(
        &s,
        n,
        vz,
        FastSettings {
            admm_max_iter: 0,
            ..FastSettings::default()
        },
    );
    off.refs_mut().copy_from_slice(&refs);
    assert!(matches!(off.solve(&x0), FastOutcome::Declined(_)));
}

/// The ADMM predictor allocates nothing either: cold starts (no warm guess) of the S1
/// climb, each forced by clearing the stored active set.
#[test]
fn cold_start_via_admm_is_allocation_free() {
    let s = setup();
    let n = 100;
    let mut fp = fast(&s, n, S1_VZ);
    let mut used_admm = 0;
    for step in 0..5 {
        let refs = figure8_refs(0.02 * step as f64, n);
        fp.refs_mut().copy_from_slice(&refs);
        fp.set_active_set(
            core::iter::empty(),
            core::iter::empty::<(usize, usize, bool)>(),
        );
        let x = State::zeros();
        let (out, used) = common::count(|| fp.solve(&x));
        assert_eq!(used, 0, "cold start allocated ({out:?})");
        if let FastOutcome::ActiveSet {
            admm_iterations, ..
        } = out
        {
            used_admm += usize::from(admm_iterations > 0);
        }
    }
    assert_eq!(
        used_admm, 5,
        "every cold start should have used the predictor"
    );
}
