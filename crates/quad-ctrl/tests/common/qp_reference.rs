//! The fast path's test harness: an independent solve of the MPC's QP (a condensed dense
//! QP, inputs and slacks only, built here from scratch from the model, the weights and
//! each state row's `c`, solved by Clarabel at tight tolerances and polished on its active
//! set), the comparison of a fast-path answer with it, and the hand-over of its active set.
//! Included by the fast-path test binaries with `#[path]`.
#![allow(dead_code, clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use quad_ctrl::control::lqr::{LqrDesign, REPORT_Q, REPORT_R};
use quad_ctrl::control::mpc::fast::{FastMpc, FastOutcome, FastSettings, VzBound};
use quad_ctrl::control::mpc::StateRows;
use quad_dyn::{Figure8, Input, MatA, MatB, Params, Quadrotor, Reference, State};

pub struct Setup {
    pub design: LqrDesign,
    pub a: MatA,
    pub b: MatB,
    pub p: MatA,
    pub q: State,
    pub r: Input,
    pub du_lo: f64,
    pub du_hi: f64,
}

pub fn setup() -> Setup {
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
pub fn reference_solve(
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
pub fn reference_solve_rows(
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
pub fn objective(
    s: &Setup,
    x0: &State,
    refs: &[State],
    rows: &StateRows,
    plan: &DVector<f64>,
) -> f64 {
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
pub const S1_VZ: VzBound = VzBound::Soft {
    vz_max: 1.5,
    rho: 1e4,
};

pub fn fast(s: &Setup, n: usize, vz: VzBound) -> FastMpc {
    fast_with(s, n, vz, FastSettings::default())
}

pub fn fast_with(s: &Setup, n: usize, vz: VzBound, settings: FastSettings) -> FastMpc {
    let rows = StateRows::from_vz(vz);
    FastMpc::new(&s.design, &s.q, &s.r, n, s.du_lo, s.du_hi, &rows, settings).unwrap()
}

pub fn figure8_refs(t: f64, n: usize) -> Vec<State> {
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
pub fn check(
    s: &Setup,
    fp: &mut FastMpc,
    x0: &State,
    refs: &[State],
    vz: VzBound,
) -> Option<FastOutcome> {
    check_rows(s, fp, x0, refs, &StateRows::from_vz(vz))
}

/// [`check`] with any state rows (those of `fp`).
pub fn check_rows(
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

/// Active set of a reference plan: rotors at a bound, vz at +-1.5 or beyond (relaxed).
pub fn hand_over(s: &Setup, fp: &mut FastMpc, x0: &State, plan: &DVector<f64>, n: usize) {
    let rows = *fp.state_rows();
    hand_over_rows(s, fp, x0, plan, n, &rows);
}

/// Active set of a reference plan: rotors at a bound, state rows at their bound, soft
/// rows beyond it (relaxed).
pub fn hand_over_rows(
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
