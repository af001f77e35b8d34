//! The MPC's `deadline` and `max_work` (issue 12): a step stopped by either answers with
//! a finite command inside the rotor box and the status that says why, promptly; the
//! work budget is deterministic; options and validation name the setting.

use quad_ctrl::control::lqr::{Lqr, LqrForm, LqrSettings};
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus, DEFAULT_MAX_SHIFT};
use quad_ctrl::factory::{build, ControllerKind, ControllerSpec, OptValue, Options, Setup};
use quad_dyn::{AnyReference, Hover, Input, Params, Quadrotor, Reference, State};
use std::time::Instant;

/// Hover at (0, 0, 10) m, the envelope study's reference.
fn reference() -> AnyReference {
    AnyReference::Hover(Hover {
        pos: quad_dyn::prelude::Vector3::new(0.0, 0.0, 10.0),
        yaw: 0.0,
    })
}

/// A hard start: 10 m below and 6 m aside, climbing, tilted and tumbling (rotor, vz,
/// tilt and rate bounds all active in the plan).
fn hard_state() -> State {
    let mut x = State::zeros();
    x[0] = 6.0;
    x[2] = 0.0;
    x[3] = -4.0;
    x[5] = 3.0;
    x[6] = 0.6;
    x[7] = -0.6;
    x[9] = 3.0;
    x[10] = -3.0;
    x[11] = 3.0;
    x
}

fn mpc(settings: MpcSettings) -> Mpc {
    Mpc::new(
        Quadrotor::new(Params::default()).unwrap(),
        reference(),
        settings,
    )
    .unwrap()
}

fn in_box(m: &Mpc, u: &Input) -> bool {
    let (lo, hi) = m.thrust_bounds();
    u.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi)
}

/// The allowance for a step over a tiny deadline in these tests: the stated overhead is
/// one unit of work (docs/fastpath.md), tens of microseconds here; a loaded 2-core
/// machine (load average 11 measured while this was written) can deschedule a thread
/// for much longer, so the bound only catches a step that did the work anyway (an
/// unlimited Clarabel solve of this state took 1.5 s under that load).
const PROMPT: f64 = 0.25;

#[test]
fn a_tiny_deadline_answers_promptly_inside_the_rotor_box() {
    for fast_path in [true, false] {
        for horizon in [50, 200] {
            let mut m = mpc(MpcSettings {
                horizon,
                fast_path,
                deadline: 1e-9,
                ..MpcSettings::default()
            });
            let x = hard_state();
            for k in 0..3 {
                let t = 0.02 * k as f64;
                let start = Instant::now();
                let u = m.control(t, &x).unwrap();
                let wall = start.elapsed().as_secs_f64();
                assert_eq!(m.last_status(), MpcStatus::Deadline, "N = {horizon}");
                assert!(in_box(&m, &u), "{u}");
                assert!(wall < PROMPT, "N = {horizon}: {wall} s");
                assert_eq!(
                    m.path_counts().clarabel,
                    0,
                    "no Clarabel call past the deadline"
                );
                // no plan was ever solved: the saturated LQR move, realized as applied
                assert!(m.qp_move().is_none());
            }
            let c = m.status_counts();
            assert_eq!((c.deadline, c.steps(), c.solved), (3, 3, 0));
            assert_eq!(c.fallbacks(), 3);
        }
    }
}

#[test]
fn the_lqr_fallback_is_the_envelope_lqr_command_realized_once() {
    // With no plan to shift, the fallback is documented as the LQR move of this MPC's
    // design: the envelope-form `Lqr` built from the same weights, period, limits and
    // tilt limit, which realizes its moments at the real attitude and compensates its
    // collective for the tilt itself. Checked against that controller, built on its
    // own, at the tilted, tumbling hard state and at a hover state rolled 0.5 rad. (It
    // was realized a second time by the MPC, which at this state distorted the
    // moments enough to spin the vehicle past the monitor's 15 rad/s on an envelope
    // start under a 2 ms deadline; docs/fastpath.md.)
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut rolled = reference().sample(0.0).state();
    rolled[6] = 0.5;
    rolled[2] = 7.0;
    for x in [hard_state(), rolled] {
        for settings in [
            MpcSettings {
                horizon: 50,
                deadline: 1e-9,
                ..MpcSettings::default()
            },
            MpcSettings {
                horizon: 50,
                max_work: 1,
                ..MpcSettings::default()
            },
        ] {
            let mut m = mpc(settings);
            let lqr = Lqr::new(
                model,
                reference(),
                LqrSettings {
                    q: settings.q,
                    r: settings.r,
                    dt: settings.dt,
                    limits: settings.limits,
                    form: LqrForm::Envelope,
                    max_tilt: settings.max_tilt,
                    ..LqrSettings::default()
                },
            )
            .unwrap();
            let (expected, _) = lqr.command(0.0, &x);
            let u = m.control(0.0, &x).unwrap();
            assert!(
                matches!(m.last_status(), MpcStatus::Deadline | MpcStatus::WorkBudget),
                "{:?}",
                m.last_status()
            );
            assert!(m.qp_move().is_none(), "no plan: the LQR fallback");
            assert!(in_box(&m, &u), "{u}");
            let err = (u - expected).amax();
            assert!(err <= 1e-12, "fallback {u} vs LQR {expected}: {err} N");
        }
    }
}

#[test]
fn clarabel_gets_the_time_left() {
    // Clarabel only, N = 200: this state takes it about 50 iterations; with less time
    // left it stops at its first iteration check past the time left and the step says
    // `deadline`. Wall-clock bounds are relative to the unlimited solve in the same
    // test (the shared machine's load moves both alike).
    let x = hard_state();
    let mut free = mpc(MpcSettings {
        horizon: 200,
        fast_path: false,
        ..MpcSettings::default()
    });
    free.control(0.0, &x).unwrap();
    let start = Instant::now();
    free.control(0.0, &x).unwrap();
    let wall_free = start.elapsed().as_secs_f64();
    let full_iterations = free.qp_solution().iterations;
    assert_eq!(free.last_status(), MpcStatus::Solved);
    // A finite deadline times one Clarabel solve at construction (the QP as built:
    // the reference at the origin, a few iterations); Clarabel is only started with at
    // least that much time left, so the deadline here is twice that solve. A timing
    // test on a shared machine: a preempted calibration can make that deadline long
    // enough for the whole solve, so up to five fresh MPCs are tried; every attempt
    // must be consistent, one must show the cut.
    let mut cut = None;
    for _ in 0..5 {
        let mut m = mpc(MpcSettings {
            horizon: 200,
            fast_path: false,
            deadline: 1e3,
            ..MpcSettings::default()
        });
        let calibration = m.clarabel_fastest_solve().expect("timed at construction");
        let calibration_iterations = m.qp_solution().iterations;
        assert!(
            calibration_iterations * 3 <= full_iterations,
            "the calibration solve took {calibration_iterations} iterations"
        );
        m.set_deadline(2.0 * calibration).unwrap();
        m.control(0.0, &x).unwrap();
        let start = Instant::now();
        let u = m.control(0.0, &x).unwrap();
        let wall = start.elapsed().as_secs_f64();
        assert!(in_box(&m, &u));
        let c = m.status_counts();
        assert_eq!(c.deadline + c.solved, 2, "{c:?}");
        assert_eq!(
            c.time_limit, c.deadline,
            "every deadline step is Clarabel's stop"
        );
        let its = m.qp_solution().iterations;
        if m.last_status() == MpcStatus::Deadline {
            assert!(its < full_iterations, "{its} of {full_iterations}");
            if c.deadline == 2 && its * 2 <= full_iterations && wall < 0.7 * wall_free {
                cut = Some((its, wall));
                break;
            }
        }
    }
    let (its, wall) = cut.expect("no attempt stopped Clarabel early at its time limit");
    assert!(
        full_iterations >= 20,
        "{its} of {full_iterations}; {wall} of {wall_free} s"
    );
}

#[test]
fn clarabel_is_not_started_when_less_time_is_left_than_its_fastest_solve() {
    // Clarabel only, N = 50: an unlimited solve records the fastest finished solve;
    // with a deadline of a tenth of it the next step does not call Clarabel at all
    // (it could only stop at the deadline without a plan, late by its start) and
    // answers `deadline` with the shifted plan; with the deadline lifted again it
    // solves.
    let x = hard_state();
    let mut m = mpc(MpcSettings {
        horizon: 50,
        fast_path: false,
        ..MpcSettings::default()
    });
    assert_eq!(m.clarabel_fastest_solve(), None);
    m.control(0.0, &x).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Solved);
    let fastest = m.clarabel_fastest_solve().expect("one finished solve");
    assert!(fastest > 0.0 && fastest.is_finite());
    let (lo, hi) = m.thrust_bounds();
    let next = m.planned_input(1).unwrap().map(|v| v.clamp(lo, hi));
    m.set_deadline(0.1 * fastest).unwrap();
    let calls = m.path_counts().clarabel;
    let u = m.control(0.02, &x).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Deadline);
    assert_eq!(m.path_counts().clarabel, calls, "Clarabel was started");
    assert_eq!(m.status_counts().time_limit, 0);
    assert_eq!(m.qp_move(), Some(next), "the shifted plan");
    assert!(in_box(&m, &u));
    m.set_deadline(f64::INFINITY).unwrap();
    m.control(0.04, &x).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Solved);
    assert_eq!(m.path_counts().clarabel, calls + 1);
    // bad values are refused, naming the setting, and the deadline stays
    for bad in [f64::NAN, 0.0, -1e-3] {
        let e = m.set_deadline(bad).unwrap_err().to_string();
        assert!(e.contains("deadline"), "{e}");
    }
    assert_eq!(m.settings().deadline, f64::INFINITY);
}

#[test]
fn out_of_budget_after_a_solved_step_applies_the_shifted_plan() {
    // A hover step is certified by the unconstrained plan (no work counted); the hard
    // step after it needs Clarabel, which a budget of 1 unit cannot pay for: the plan of
    // the hover step, shifted by one step, is applied.
    let hover = reference().sample(0.0).state();
    let mut m = mpc(MpcSettings {
        horizon: 50,
        max_work: 1,
        ..MpcSettings::default()
    });
    m.control(0.0, &hover).unwrap();
    assert_eq!(m.last_status(), MpcStatus::Solved);
    let (lo, hi) = m.thrust_bounds();
    let next = m.planned_input(1).unwrap().map(|v| v.clamp(lo, hi));
    m.control(0.02, &hard_state()).unwrap();
    assert_eq!(m.last_status(), MpcStatus::WorkBudget);
    assert_eq!(m.qp_move(), Some(next));
    // and a budget that is not exhausted changes nothing
    let x = hard_state();
    let mut free = mpc(MpcSettings::default());
    let mut big = mpc(MpcSettings {
        max_work: 1_000_000,
        deadline: 1e3,
        ..MpcSettings::default()
    });
    assert_eq!(
        free.control(0.0, &x).unwrap(),
        big.control(0.0, &x).unwrap()
    );
    assert_eq!(big.last_status(), MpcStatus::Solved);
}

#[test]
fn an_exhausted_work_budget_is_deterministic() {
    let x = hard_state();
    for (fast_path, max_work) in [(true, 1), (true, 3), (false, 2)] {
        let run = || {
            let mut m = mpc(MpcSettings {
                horizon: 100,
                fast_path,
                max_work,
                ..MpcSettings::default()
            });
            let mut out = Vec::new();
            for k in 0..4 {
                let mut xk = x;
                xk[2] += 0.1 * k as f64;
                let u = m.control(0.02 * k as f64, &xk).unwrap();
                assert!(in_box(&m, &u));
                out.push((u, m.last_status()));
            }
            (out, m.status_counts())
        };
        let (a, ca) = run();
        let (b, cb) = run();
        assert_eq!(a, b, "fast path {fast_path}, max_work {max_work}");
        assert_eq!(ca, cb);
        assert!(
            ca.work_budget >= 1,
            "fast path {fast_path}, max_work {max_work}: {ca:?}"
        );
        assert_eq!(a[0].1, MpcStatus::WorkBudget);
    }
}

#[test]
fn deadline_options_alias_and_validation_name_the_setting() {
    let setup = Setup::default();
    let parse = |pairs: &[(&'static str, OptValue)]| {
        let mut o = Options::new();
        for (k, v) in pairs {
            o.insert(*k, v.clone());
        }
        ControllerSpec::parse(ControllerKind::Mpc, &setup, o)
    };
    let Ok(ControllerSpec::Mpc(s)) = parse(&[("time_limit", OptValue::Float(0.01))]) else {
        panic!("time_limit is an alias of deadline")
    };
    assert_eq!(s.deadline, 0.01);
    let Ok(ControllerSpec::Mpc(s)) = parse(&[
        ("deadline", OptValue::Float(0.005)),
        ("max_work", OptValue::Int(40)),
    ]) else {
        panic!("deadline and max_work are options")
    };
    assert_eq!((s.deadline, s.max_work), (0.005, 40));
    let e = parse(&[
        ("deadline", OptValue::Float(0.01)),
        ("time_limit", OptValue::Float(0.01)),
    ])
    .err()
    .unwrap();
    assert!(e.to_string().contains("deadline"), "{e}");
    for bad in [f64::NAN, -1.0, 0.0] {
        let mut o = Options::new();
        o.insert("deadline", OptValue::Float(bad));
        let e = build("mpc", &setup, o).err().unwrap();
        assert!(e.to_string().contains("deadline"), "{bad}: {e}");
    }
    let mut o = Options::new();
    o.insert("max_work", OptValue::Int(-1));
    let e = build("mpc", &setup, o).err().unwrap();
    assert!(e.to_string().contains("max_work"), "{e}");
}

#[test]
fn a_plan_is_shifted_for_at_most_max_shift_steps_then_the_lqr_move_closes_the_loop() {
    // Certified at hover (no work counted), then hard steps that one unit of work cannot
    // certify: the hover plan's moves 1..=max_shift, then the envelope LQR move.
    let hover = reference().sample(0.0).state();
    let x = hard_state();
    for max_shift in [0, 2, 4] {
        let mut m = mpc(MpcSettings {
            horizon: 50,
            max_work: 1,
            max_shift,
            ..MpcSettings::default()
        });
        m.control(0.0, &hover).unwrap();
        assert_eq!(m.last_status(), MpcStatus::Solved);
        let (lo, hi) = m.thrust_bounds();
        let planned: Vec<Input> = (0..50)
            .map(|k| m.planned_input(k).unwrap().map(|v| v.clamp(lo, hi)))
            .collect();
        for (k, planned_k) in planned.iter().enumerate().take(max_shift + 3).skip(1) {
            let t = 0.02 * k as f64;
            let u = m.control(t, &x).unwrap();
            assert_eq!(m.last_status(), MpcStatus::WorkBudget);
            if k <= max_shift {
                assert_eq!(
                    m.qp_move(),
                    Some(*planned_k),
                    "max_shift {max_shift}, step {k}"
                );
            } else {
                assert_eq!(u, m.lqr_move(t, &x), "max_shift {max_shift}, step {k}");
                assert_eq!(m.qp_move(), None);
            }
        }
    }
    assert_eq!(MpcSettings::default().max_shift, DEFAULT_MAX_SHIFT);
    // the report's configuration shifts the whole plan, as before the setting existed
    assert_eq!(MpcSettings::report(true).max_shift, usize::MAX);
    let setup = Setup::default();
    let mut o = Options::new();
    o.insert("max_shift", OptValue::Int(7));
    let Ok(ControllerSpec::Mpc(s)) = ControllerSpec::parse(ControllerKind::Mpc, &setup, o) else {
        panic!("max_shift is an option")
    };
    assert_eq!(s.max_shift, 7);
    let mut o = Options::new();
    o.insert("max_shift", OptValue::Int(-1));
    let e = build("mpc", &setup, o).err().unwrap();
    assert!(e.to_string().contains("max_shift"), "{e}");
}
