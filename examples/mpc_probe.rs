//! Closed-loop probe of the MPC on scenario S1, and the accuracy / speed sweep of the
//! Clarabel settings against the exact solution on the active set (docs/mpc.md).
//!
//! ```text
//! cargo run --release --example mpc_probe -- run [horizon] [both|control|state]
//! cargo run --release --example mpc_probe -- sweep [horizon] [stride]
//! cargo run --release --example mpc_probe -- cold [horizon] [admm_sigma] [admm_max_iter]
//! ```
//!
//! `cold` times the first step of S1 (at rest, the reference climbing away: a cold start
//! with many active bounds) five times from a reset controller, and prints which path
//! answered and the fast path's outcome (ADMM iterations, corrections, active rows).

use quad_ctrl::control::mpc::exact::{active_set, solve_on_active_set};
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_dyn::{Quadrotor, State};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn run(horizon: usize, which: &str) -> Res<()> {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params)?;
    for (label, state) in [("control-only", false), ("control+state", true)] {
        if (which == "control" && state) || (which == "state" && !state) {
            continue;
        }
        let settings = MpcSettings {
            horizon,
            state_constraints: state,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(model, sc.reference, settings)?;
        let res = simulate(&mut mpc, &sc)?;
        let m = &res.metrics;
        let c = mpc.status_counts();
        println!(
            "N={horizon} {label}: MSE x {:.4} y {:.4} z {:.4} | max|vz| {:.3} | step median {:.3} ms max {:.3} ms | fallbacks {} (shifted {}, lqr {}; max_iter {}, almost {}, numerical {}, infeasible {}) | diverged {}",
            m.mse[0], m.mse[1], m.mse[2], m.max_abs_vz,
            m.compute_median * 1e3, m.compute_max * 1e3,
            res.fallbacks, c.fallback_shifted, c.fallback_lqr, c.max_iterations, c.almost_solved, c.numerical, c.infeasible,
            res.diverged
        );
    }
    Ok(())
}

fn sweep(horizon: usize, stride: usize) -> Res<()> {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params)?;
    let base = MpcSettings {
        horizon,
        ..MpcSettings::default()
    };
    // Recorded closed-loop states (control + state constraints, default settings).
    let mut rec = Mpc::new(model, sc.reference, base)?;
    let res = simulate(&mut rec, &sc)?;
    let states: Vec<(f64, State)> = res
        .log
        .t
        .iter()
        .zip(res.log.x.iter())
        .step_by(stride)
        .map(|(t, x)| (*t, *x))
        .collect();
    let hover = model.hover_input();
    println!(
        "N={horizon}: {} recorded states (stride {stride})",
        states.len()
    );
    let only = std::env::var("MPC_SWEEP").ok();
    // (label, tol, iterative refinement, state constraints, soft, relative coords)
    #[rustfmt::skip]
    let table: [(&str, f64, bool, bool, bool, bool); 14] = [
        ("clarabel defaults (tol 1e-8, IR on)", 1e-8, true, true, true, true),
        ("tol 1e-8, IR off", 1e-8, false, true, true, true),
        ("tol 1e-6, IR off", 1e-6, false, true, true, true),
        ("tol 1e-9, IR off", 1e-9, false, true, true, true),
        ("tol 1e-10, IR off", 1e-10, false, true, true, true),
        ("tol 1e-10, IR on", 1e-10, true, true, true, true),
        ("tol 1e-11, IR off (default)", 1e-11, false, true, true, true),
        ("tol 1e-11, IR on", 1e-11, true, true, true, true),
        ("hard vz, tol 1e-11", 1e-11, false, true, false, true),
        ("control-only, tol 1e-8 IR on", 1e-8, true, false, true, true),
        ("control-only, tol 1e-10", 1e-10, false, false, true, true),
        ("control-only, tol 1e-11", 1e-11, false, false, true, true),
        ("absolute coords, tol 1e-8", 1e-8, false, true, true, false),
        ("absolute coords, tol 1e-11", 1e-11, false, true, true, false),
    ];
    let mut variants: Vec<(&str, MpcSettings)> = Vec::new();
    for &(name, tol, ir, sc, soft, rel) in &table {
        let mut v = base;
        v.tol = tol;
        v.iterative_refinement = ir;
        v.state_constraints = sc;
        v.vz_soft = soft;
        v.relative_to_reference = rel;
        variants.push((name, v));
    }
    let variants: Vec<_> = variants
        .into_iter()
        .enumerate()
        .filter(|(i, _)| {
            only.as_ref()
                .is_none_or(|o| o.split(',').any(|v| v == i.to_string()))
        })
        .map(|(_, v)| v)
        .collect();
    for (name, s) in variants {
        let mut mpc = Mpc::new(model, sc.reference, s)?;
        let mut times = Vec::new();
        let (mut iters, mut max_err, mut over6, mut over4, mut fails) = (0u64, 0.0f64, 0, 0, 0);
        let (mut uncert, mut n_act, mut max_mult) = (0usize, 0usize, 0.0f64);
        for (t, x) in states.iter() {
            let start = Instant::now();
            let u = mpc.control(*t, x)?;
            times.push(start.elapsed().as_secs_f64());
            let qp = mpc.qp_data();
            let act = active_set(&mpc.qp_solution(), qp.n_eq);
            let exs = solve_on_active_set(&qp, &act)?;
            if !exs.certified(1e-7) {
                uncert += 1;
            }
            let l = qp.layout;
            let mut real_active = false;
            for (r, y) in act.iter().zip(&exs.multipliers) {
                if !(l.soft() && *r >= l.vz_row && (*r - l.vz_row) % 3 == 2) {
                    real_active = true;
                }
                if *r >= l.vz_row {
                    max_mult = max_mult.max(*y);
                }
            }
            n_act += usize::from(real_active);
            let ex = [exs.z[0], exs.z[1], exs.z[2], exs.z[3]];
            iters += mpc.qp_solution().iterations as u64;
            if mpc.status_counts().fallbacks() > fails {
                fails = mpc.status_counts().fallbacks();
            }
            let mut num: f64 = 0.0;
            let mut den: f64 = 1e-3;
            for i in 0..4 {
                num = num.max((u[i] - hover[i] - ex[i]).abs());
                den = den.max(ex[i].abs());
            }
            let e = num / den;
            max_err = max_err.max(e);
            if e > 1e-6 {
                over6 += 1;
            }
            if e > 1e-4 {
                over4 += 1;
            }
        }
        times.sort_by(|a, b| a.total_cmp(b));
        println!(
            "  {name:36} median {:.3} ms  max {:.3} ms  iters/solve {:.1}  max rel err {:.2e}  >1e-6: {over6}  >1e-4: {over4}  fallbacks {fails}  active {n_act} uncertified {uncert} max vz-row multiplier {max_mult:.3e}",
            times[times.len() / 2] * 1e3,
            times[times.len() - 1] * 1e3,
            iters as f64 / times.len() as f64,
            max_err
        );
    }
    Ok(())
}

fn cold(horizon: usize, sigma: f64, max_iter: usize) -> Res<()> {
    use quad_ctrl::control::controller::Controller;
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params)?;
    let mut settings = MpcSettings {
        horizon,
        ..MpcSettings::default()
    };
    settings.fast.admm_sigma = sigma;
    settings.fast.admm_max_iter = max_iter;
    let mut mpc = Mpc::new(model, sc.reference, settings)?;
    for _ in 0..5 {
        mpc.reset();
        let start = Instant::now();
        let _ = mpc.control(0.0, &sc.x0)?;
        println!(
            "N={horizon} admm_sigma={sigma} admm_max_iter={max_iter}: first step {:.2} ms, path {:?}, {:?}",
            start.elapsed().as_secs_f64() * 1e3,
            mpc.last_path(),
            mpc.last_fast_outcome()
        );
    }
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(String::as_str).unwrap_or("run");
    let horizon: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(50);
    match mode {
        "sweep" => {
            let stride: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(10);
            sweep(horizon, stride)
        }
        "cold" => {
            let sigma: f64 = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(10.0);
            let max_iter: usize = args.get(4).map(|s| s.parse()).transpose()?.unwrap_or(200);
            cold(horizon, sigma, max_iter)
        }
        _ => run(horizon, args.get(3).map(String::as_str).unwrap_or("both")),
    }
}
