//! The NDI gain studies of `docs/controllers.md`, reproducible (about 30 s each):
//!
//! ```text
//! cargo run --release --example ndi_tuning -- grid          # S1 MSE over (w_i, w_o)
//! cargo run --release --example ndi_tuning -- mismatch      # plant mass / inertia off
//! cargo run --release --example ndi_tuning -- compensation  # ANDI with and without it
//! ```
//!
//! Outer loop per axis: triple closed-loop pole at `-w_o` (`Kv = 3 w_o`,
//! `Kp = 3 w_o^2`, `Ki = w_o^3`); inner loop: roll/pitch `att_kp = w_i^2`,
//! `att_kd = 2 w_i`, yaw at `w_i / 2`. Prints S1 MSE of NDI (true state) and of
//! ANDI with the same gains.

#![allow(clippy::print_stdout)]

use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::sim::{simulate, Scenario};
use quad_dyn::prelude::*;

fn gains(wi: f64, wo: f64) -> NdiSettings {
    NdiSettings {
        kp: Vector3::repeat(3.0 * wo * wo),
        kv: Vector3::repeat(3.0 * wo),
        ki: Vector3::repeat(wo * wo * wo),
        att_kp: Vector3::new(wi * wi, wi * wi, wi * wi / 4.0),
        att_kd: Vector3::new(2.0 * wi, 2.0 * wi, wi),
        ..NdiSettings::default()
    }
}

fn s1_gain_grid() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    println!("| w_i | w_o | NDI x | NDI y | NDI z | ANDI x | ANDI y | ANDI z |");
    println!("|---|---|---|---|---|---|---|---|");
    for wi in [10.0, 20.0, 30.0] {
        for wo in [2.0, 3.0, 4.0, 5.0, 6.0] {
            let s = gains(wi, wo);
            let mut ndi = Ndi::new(model, sc.reference, s).unwrap();
            let rn = simulate(&mut ndi, &sc).unwrap();
            let a = AndiSettings {
                ndi: s,
                ..Default::default()
            };
            let mut andi = Andi::new(model, sc.reference, a).unwrap();
            let ra = simulate(&mut andi, &sc).unwrap();
            let (n, m) = (rn.metrics.mse, ra.metrics.mse);
            let fmt = |r: &quad_ctrl::sim::SimResult, v: f64| {
                if r.diverged {
                    "diverged".to_string()
                } else {
                    format!("{v:.2e}")
                }
            };
            println!(
                "| {wi} | {wo} | {} | {} | {} | {} | {} | {} |",
                fmt(&rn, n[0]),
                fmt(&rn, n[1]),
                fmt(&rn, n[2]),
                fmt(&ra, m[0]),
                fmt(&ra, m[1]),
                fmt(&ra, m[2])
            );
        }
    }
}

/// Plant mass and inertias off by (+10 %, +30 %) and (-10 %, -30 %), controller on the
/// nominal model, true state.
fn s1_model_mismatch() {
    let model = Quadrotor::new(Scenario::s1().params).unwrap();
    println!("| plant | w_i | w_o | NDI x | NDI y | NDI z |");
    println!("|---|---|---|---|---|---|");
    for (label, mf, jf) in [
        ("m +10 %, I +30 %", 1.1, 1.3),
        ("m -10 %, I -30 %", 0.9, 0.7),
    ] {
        let mut sc = Scenario::s1();
        sc.params.mass *= mf;
        sc.params.ix *= jf;
        sc.params.iy *= jf;
        sc.params.iz *= jf;
        for (wi, wo) in [(20.0, 4.0), (20.0, 5.0), (30.0, 6.0), (30.0, 8.0)] {
            let mut ndi = Ndi::new(model, sc.reference, gains(wi, wo)).unwrap();
            let m = simulate(&mut ndi, &sc).unwrap().metrics.mse;
            println!(
                "| {label} | {wi} | {wo} | {:.2e} | {:.2e} | {:.2e} |",
                m[0], m[1], m[2]
            );
        }
    }
}

/// ANDI at the default gains with and without the wind compensation.
fn s1_andi_compensation() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    for comp in [true, false] {
        let a = AndiSettings {
            wind_compensation: comp,
            ..Default::default()
        };
        let mut andi = Andi::new(model, sc.reference, a).unwrap();
        let m = simulate(&mut andi, &sc).unwrap().metrics;
        println!(
            "ANDI compensation {comp}: mse {:.3e} {:.3e} {:.3e}, wind-est rms {:.3} N",
            m.mse[0],
            m.mse[1],
            m.mse[2],
            m.wind_est_rms.unwrap()
        );
    }
}

fn main() -> std::process::ExitCode {
    match std::env::args().nth(1).as_deref() {
        Some("grid") => s1_gain_grid(),
        Some("mismatch") => s1_model_mismatch(),
        Some("compensation") => s1_andi_compensation(),
        _ => {
            eprintln!("usage: ndi_tuning grid | mismatch | compensation");
            return std::process::ExitCode::FAILURE;
        }
    }
    std::process::ExitCode::SUCCESS
}
