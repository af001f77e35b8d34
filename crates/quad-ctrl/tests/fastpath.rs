//! The MPC fast path against an independent solve of the same QP: a condensed dense QP
//! (inputs and slacks only) built here from scratch and solved by Clarabel at tight
//! tolerances. The fast path must match it to 1e-6 relative or decline.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use quad_ctrl::control::lqr::{LqrDesign, REPORT_Q, REPORT_R};
use quad_ctrl::control::mpc::fast::{FastMpc, FastOutcome, FastSettings, VzBound};
use quad_ctrl::control::mpc::StateRows;
use quad_dyn::{Figure8, Input, MatA, MatB, Params, Quadrotor, Reference, State};

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

struct Setup {
    design: LqrDesign,
    a: MatA,
    b: MatB,
    p: MatA,
    q: State,
    r: Input,
    du_lo: f64,
    du_hi: f64,
}

fn setup() -> Setup {
    let m = Quadrotor::new(Params::default()).unwrap();
    let design = LqrDesign::new(&m, 0.0, &REPORT_Q, &REPORT_R, 0.02).unwrap();
    let q = State::from_column_slice(&REPORT_Q);
    let r = Input::from_column_slice(&REPORT_R);
    let h = m.params().hover_thrust();
    Setup {
        design,
        a: design.ad,
        b: design.bd,
        p: design.p,
        q,
        r,
        du_lo: 0.0625 * h - h,
        du_hi: 3.0625 * h - h,
    }
}

/// Condensed dense QP solved by Clarabel; returns the input plan (4N).
fn reference_solve(
    s: &Setup,
    n: usize,
    x0: &State,
    refs: &[State],
    vz: VzBound,
) -> (DVector<f64>, bool) {
    reference_solve_rows(s, n, x0, refs, &StateRows::from_vz(vz))
}

/// [`reference_solve`] with any state rows `|c' x_k| <= b` (hard, or soft with one slack
/// per row and step, cost `rho` per unit), each written here from its `c`.
fn reference_solve_rows(
    s: &Setup,
    n: usize,
    x0: &State,
    refs: &[State],
    state_rows: &StateRows,
) -> (DVector<f64>, bool) {
    let nu = 4 * n;
    let srows = state_rows.as_slice();
    // slack index per (row, step) for the soft rows
    let soft_rows: Vec<usize> = (0..srows.len()).filter(|&j| srows[j].is_soft()).collect();
    let ns = soft_rows.len() * n;
    let slack = |j: usize, k: usize| {
        let sj = soft_rows.iter().position(|&r| r == j).unwrap();
        nu + sj * n + k - 1
    };
    let nz = nu + ns;
    // x_k = Phi_k x0 + Gamma_k du, k = 1..N
    let a = DMatrix::from_column_slice(12, 12, s.a.as_slice());
    let b = DMatrix::from_column_slice(12, 4, s.b.as_slice());
    let mut phi = Vec::new();
    let mut gam = Vec::new();
    let mut pk = DMatrix::<f64>::identity(12, 12);
    let mut gk = DMatrix::<f64>::zeros(12, nu);
    for k in 0..n {
        let mut g_next = &a * &gk;
        g_next.view_mut((0, 4 * k), (12, 4)).copy_from(&b);
        pk = &a * &pk;
        gk = g_next;
        phi.push(pk.clone());
        gam.push(gk.clone());
    }
    let x0d = DVector::from_column_slice(x0.as_slice());
    let mut h = DMatrix::<f64>::zeros(nz, nz);
    let mut f = DVector::<f64>::zeros(nz);
    for i in 0..nu {
        h[(i, i)] = s.r[i % 4];
    }
    for k in 1..=n {
        let w = if k < n {
            DMatrix::from_diagonal(&DVector::from_column_slice(s.q.as_slice()))
        } else {
            DMatrix::from_column_slice(12, 12, s.p.as_slice())
        };
        let g = &gam[k - 1];
        let free = &phi[k - 1] * &x0d - DVector::from_column_slice(refs[k - 1].as_slice());
        let hk = g.transpose() * &w * g;
        let fk = g.transpose() * &w * free;
        let mut hv = h.view_mut((0, 0), (nu, nu));
        hv += &hk;
        let mut fv = f.rows_mut(0, nu);
        fv += &fk;
    }
    for (sj, &j) in soft_rows.iter().enumerate() {
        for k in 1..=n {
            f[nu + sj * n + k - 1] = srows[j].rho.unwrap();
        }
    }
    // constraints G z <= hvec
    let mut rows: Vec<DVector<f64>> = Vec::new();
    let mut rhs = Vec::new();
    for i in 0..nu {
        let mut e = DVector::zeros(nz);
        e[i] = 1.0;
        rows.push(e.clone());
        rhs.push(s.du_hi);
        rows.push(-e);
        rhs.push(-s.du_lo);
    }
    for (j, row) in srows.iter().enumerate() {
        let c = DVector::from_column_slice(row.c.as_slice());
        for k in 1..=n {
            let g = gam[k - 1].transpose() * &c;
            let free = c.dot(&(&phi[k - 1] * &x0d));
            for sign in [1.0, -1.0] {
                let mut e = DVector::zeros(nz);
                e.rows_mut(0, nu).copy_from(&(&g * sign));
                if row.is_soft() {
                    e[slack(j, k)] = -1.0;
                }
                rows.push(e);
                rhs.push(row.bound - sign * free);
            }
            if row.is_soft() {
                let mut e = DVector::zeros(nz);
                e[slack(j, k)] = -1.0;
                rows.push(e);
                rhs.push(0.0);
            }
        }
    }
    let m = rows.len();
    let mut gmat = DMatrix::<f64>::zeros(m, nz);
    for (i, r) in rows.iter().enumerate() {
        gmat.row_mut(i).copy_from(&r.transpose());
    }
    let hu = {
        let mut t = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..nz {
            for i in 0..=j {
                if h[(i, j)] != 0.0 {
                    t.0.push(i);
                    t.1.push(j);
                    t.2.push(h[(i, j)]);
                }
            }
        }
        CscMatrix::new_from_triplets(nz, nz, t.0, t.1, t.2)
    };
    let gcsc = {
        let mut t = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..nz {
            for i in 0..m {
                if gmat[(i, j)] != 0.0 {
                    t.0.push(i);
                    t.1.push(j);
                    t.2.push(gmat[(i, j)]);
                }
            }
        }
        CscMatrix::new_from_triplets(m, nz, t.0, t.1, t.2)
    };
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-12,
        tol_gap_rel: 1e-12,
        tol_feas: 1e-12,
        tol_ktratio: 1e-10,
        max_iter: 400,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(
        &hu,
        f.as_slice(),
        &gcsc,
        &rhs,
        &[SupportedConeT::NonnegativeConeT(m)],
        settings,
    )
    .unwrap();
    solver.solve();
    assert!(
        matches!(
            solver.solution.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ),
        "reference solve: {:?}",
        solver.solution.status
    );
    // Polish: solve the equality-constrained QP on Clarabel's active set exactly (dense KKT
    // system), the "exact solution" of the QP. The set is read at several slack
    // thresholds; the first polished point that passes the dense KKT check (primal and dual
    // feasibility) is the reference. Stationarity holds by construction of the KKT solve.
    let z = DVector::from_column_slice(&solver.solution.x);
    for thr in [1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3] {
        let act: Vec<usize> = (0..m)
            .filter(|&i| rhs[i] - (gmat.row(i) * &z)[0] < thr)
            .collect();
        let na = act.len();
        let mut kkt = DMatrix::<f64>::zeros(nz + na, nz + na);
        kkt.view_mut((0, 0), (nz, nz)).copy_from(&h);
        let mut rv = DVector::<f64>::zeros(nz + na);
        rv.rows_mut(0, nz).copy_from(&(-&f));
        for (r, &i) in act.iter().enumerate() {
            for j in 0..nz {
                kkt[(nz + r, j)] = gmat[(i, j)];
                kkt[(j, nz + r)] = gmat[(i, j)];
            }
            rv[nz + r] = rhs[i];
        }
        if let Some(sol) = kkt.lu().solve(&rv) {
            if sol.iter().all(|v| v.is_finite()) {
                let zp = sol.rows(0, nz).into_owned();
                let feasible = (0..m).all(|i| (gmat.row(i) * &zp)[0] <= rhs[i] + 1e-9);
                let dual_ok = (0..na).all(|r| sol[nz + r] >= -1e-9);
                if feasible && dual_ok {
                    return (DVector::from_column_slice(&zp.as_slice()[..nu]), true);
                }
            }
        }
    }
    (DVector::from_column_slice(&solver.solution.x[..nu]), false)
}

/// The QP objective of an input plan (exact penalty form), by rollout.
fn objective(s: &Setup, x0: &State, refs: &[State], rows: &StateRows, plan: &DVector<f64>) -> f64 {
    let n = refs.len();
    let mut x = *x0;
    let mut j = 0.0;
    for k in 0..n {
        let u = Input::from_column_slice(&plan.as_slice()[4 * k..4 * k + 4]);
        j += 0.5 * (u.component_mul(&s.r)).dot(&u);
        x = s.a * x + s.b * u;
        let e = x - refs[k];
        j += if k + 1 < n {
            0.5 * e.component_mul(&s.q).dot(&e)
        } else {
            0.5 * (e.transpose() * s.p * e)[0]
        };
        for r in rows.as_slice() {
            if let Some(rho) = r.rho {
                j += rho * (r.value(&x).abs() - r.bound).max(0.0);
            }
        }
    }
    j
}

/// The S1 vz bound: soft, 1.5 m/s, exact penalty 1e4.
const S1_VZ: VzBound = VzBound::Soft {
    vz_max: 1.5,
    rho: 1e4,
};

fn fast(s: &Setup, n: usize, vz: VzBound) -> FastMpc {
    fast_with(s, n, vz, FastSettings::default())
}

fn fast_with(s: &Setup, n: usize, vz: VzBound, settings: FastSettings) -> FastMpc {
    let rows = StateRows::from_vz(vz);
    FastMpc::new(&s.design, &s.q, &s.r, n, s.du_lo, s.du_hi, &rows, settings).unwrap()
}

fn figure8_refs(t: f64, n: usize) -> Vec<State> {
    let f = Figure8::default();
    (1..=n)
        .map(|k| {
            let r = f.sample(t + 0.02 * k as f64);
            let mut x = State::zeros();
            x.fixed_rows_mut::<3>(0).copy_from(&r.pos);
            x.fixed_rows_mut::<3>(3).copy_from(&r.vel);
            x
        })
        .collect()
}

/// Compare; returns whether the fast path answered.
fn check(
    s: &Setup,
    fp: &mut FastMpc,
    x0: &State,
    refs: &[State],
    vz: VzBound,
) -> Option<FastOutcome> {
    check_rows(s, fp, x0, refs, &StateRows::from_vz(vz))
}

/// [`check`] with any state rows (those of `fp`).
fn check_rows(
    s: &Setup,
    fp: &mut FastMpc,
    x0: &State,
    refs: &[State],
    rows: &StateRows,
) -> Option<FastOutcome> {
    let n = refs.len();
    fp.refs_mut().copy_from_slice(refs);
    let out = fp.solve(x0);
    if let FastOutcome::Declined(_) = out {
        eprintln!("declined: {out:?}");
        return None;
    }
    let (reference, polished) = reference_solve_rows(s, n, x0, refs, rows);
    let mut plan = DVector::zeros(4 * n);
    for (k, u) in fp.inputs().iter().enumerate() {
        plan.rows_mut(4 * k, 4).copy_from(u);
    }
    let scale = reference.amax().max(1.0);
    let err = (&plan - &reference).amax() / scale;
    if polished {
        assert!(
            err < 1e-6,
            "{out:?}: plan differs by {err:e} relative (x0 = {x0:?})"
        );
    } else {
        // no exact reference could be certified: Clarabel's plan alone, at its accuracy
        let jf = objective(s, x0, refs, rows, &plan);
        let jr = objective(s, x0, refs, rows, &reference);
        eprintln!("unpolished reference: objective fast {jf:.12e} reference {jr:.12e}");
        assert!(
            jf <= jr + 1e-9 * jr.abs(),
            "fast plan worse than the reference"
        );
        assert!(
            err < 1e-4,
            "{out:?}: plan differs by {err:e} relative (x0 = {x0:?})"
        );
    }
    // rotor bounds hold exactly in the first move (within 1e-9 N)
    let u0 = fp.inputs()[0];
    assert!(u0
        .iter()
        .all(|v| *v <= s.du_hi + 1e-9 && *v >= s.du_lo - 1e-9));
    Some(out)
}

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

/// Active set of a reference plan: rotors at a bound, vz at +-1.5 or beyond (relaxed).
fn hand_over(s: &Setup, fp: &mut FastMpc, x0: &State, plan: &DVector<f64>, n: usize) {
    let rows = *fp.state_rows();
    hand_over_rows(s, fp, x0, plan, n, &rows);
}

/// Active set of a reference plan: rotors at a bound, state rows at their bound, soft
/// rows beyond it (relaxed).
fn hand_over_rows(
    s: &Setup,
    fp: &mut FastMpc,
    x0: &State,
    plan: &DVector<f64>,
    n: usize,
    rows: &StateRows,
) {
    use quad_ctrl::control::mpc::fast::Constraint;
    let mut active = Vec::new();
    let mut relaxed = Vec::new();
    let mut x = *x0;
    for k in 0..n {
        let u = Input::from_column_slice(&plan.as_slice()[4 * k..4 * k + 4]);
        for i in 0..4 {
            if (u[i] - s.du_hi).abs() < 1e-7 {
                active.push(Constraint::Rotor { k, i, upper: true });
            } else if (u[i] - s.du_lo).abs() < 1e-7 {
                active.push(Constraint::Rotor { k, i, upper: false });
            }
        }
        x = s.a * x + s.b * u;
        for (j, r) in rows.as_slice().iter().enumerate() {
            let v = r.value(&x);
            if (v.abs() - r.bound).abs() < 1e-7 {
                active.push(Constraint::Row {
                    k: k + 1,
                    row: j,
                    upper: v > 0.0,
                });
            } else if v.abs() > r.bound {
                relaxed.push((k + 1, j, v > 0.0));
            }
        }
    }
    fp.set_active_set(active, relaxed);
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
