//! Closed-loop probe of the MPC on scenario S1: MSE, max |vz|, step times, fallbacks.
//!
//! `cargo run --release --example mpc_probe -- [horizon] [both|control|state]`

use quad_ctrl::mpc::{Mpc, MpcSettings};
use quad_ctrl::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_dyn::Quadrotor;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let horizon: usize = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(50);
    let which = args.get(2).map(String::as_str).unwrap_or("both");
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
