//! The closed loops of `examples/c/figure8.c` and `examples/c/hover.c`, written with the
//! Rust API of quad-ctrl and quad-dyn (not the C ABI), printing the same command log.
//! `scripts/test_ffi.sh` compares the two logs byte for byte:
//!
//! ```text
//! cargo run --release -p quad-ffi --example reference_log -- figure8 [steps] > rust.log
//! ./examples/c/build/figure8 [steps] > c.log && cmp rust.log c.log
//! ```
//!
//! Log line per control step: `<controller> <k> <code> <u1> <u2> <u3> <u4>`, each thrust
//! as the 16 hex digits of its IEEE-754 bits, `code` 0 (the C side's return code; the
//! Rust loop's steps all succeed with status `solved`, checked here).
//!
//! Both loops: control period 0.02 s, plant = 20 RK4 steps of 1 ms of the model with
//! the command and the wind held over each step.
#![allow(clippy::print_stdout)]

use nalgebra::Vector3;
use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::mpc::{Mpc, MpcSettings, MpcStatus};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::estimation::{WindUkf, WindUkfSettings};
use quad_ctrl::{Controller, Observation};
use quad_dyn::{rk4_step, AnyReference, Input, Params, Quadrotor, State};
use std::fmt::Write as _;
use std::io::Write as _;
use std::time::Instant;

const DT: f64 = 0.02;
const PLANT_DT: f64 = 0.001;
const SUBSTEPS: usize = 20;

fn line(out: &mut String, name: &str, k: usize, u: &Input) {
    let _ = write!(out, "{name} {k} 0");
    for v in u.iter() {
        let _ = write!(out, " {:016x}", v.to_bits());
    }
    out.push('\n');
}

/// The plant over one control period from `t` with `u` held and the wind `wind(ts)`.
fn plant(model: &Quadrotor, x: &State, u: &Input, t: f64, wind: impl Fn(f64) -> [f64; 3]) -> State {
    let mut x = *x;
    for i in 0..SUBSTEPS {
        let ts = t + i as f64 * PLANT_DT;
        let w = Vector3::from(wind(ts));
        x = rk4_step(model, &x, u, &w, PLANT_DT);
    }
    x
}

/// The report's gust, eq. 5.15: `F_x = 5 sin(2 pi t / 50)` N.
fn gust(ts: f64) -> [f64; 3] {
    [
        5.0 * (2.0 * core::f64::consts::PI * ts / 50.0).sin(),
        0.0,
        0.0,
    ]
}

/// figure8.c: the default MPC on its default reference (the figure-8) under the gust.
fn figure8(steps: usize) -> String {
    let model = Quadrotor::new(Params::default()).expect("default parameters");
    let mut mpc =
        Mpc::new(model, AnyReference::default(), MpcSettings::default()).expect("default settings");
    let mut x = State::zeros();
    let mut out = String::new();
    let mut step_time = 0.0;
    for k in 0..steps {
        let t = k as f64 * DT;
        let t0 = Instant::now();
        let u = mpc.control(t, &x).expect("finite state");
        step_time += t0.elapsed().as_secs_f64();
        assert_eq!(mpc.last_status(), MpcStatus::Solved, "step {k}");
        line(&mut out, "mpc", k, &u);
        x = plant(&model, &x, &u, t, gust);
    }
    eprintln!(
        "reference_log figure8: {steps} steps, mean step {:.2} us",
        1e6 * step_time / steps as f64
    );
    out
}

/// hover.c: MPC, NDI and ANDI, each flying its own plant from the origin to the hover
/// point `(1, -1, 2)` m against a constant wind `(0.5, -0.3, 0)` N; a wind UKF alone fed
/// ANDI's plant state and applied thrusts.
fn hover(steps: usize) -> String {
    let model = Quadrotor::new(Params::default()).expect("default parameters");
    let target = Vector3::new(1.0, -1.0, 2.0);
    let wind = |_: f64| [0.5, -0.3, 0.0];
    let mut out = String::new();

    let mut mpc =
        Mpc::new(model, AnyReference::default(), MpcSettings::default()).expect("default settings");
    mpc.set_hover(&target).expect("finite");
    let mut x = State::zeros();
    for k in 0..steps {
        let t = k as f64 * DT;
        let u = mpc.control(t, &x).expect("finite state");
        assert_eq!(mpc.last_status(), MpcStatus::Solved, "step {k}");
        line(&mut out, "mpc", k, &u);
        x = plant(&model, &x, &u, t, wind);
    }

    let mut ndi =
        Ndi::new(model, AnyReference::default(), NdiSettings::default()).expect("default settings");
    ndi.set_hover(&target).expect("finite");
    let mut x = State::zeros();
    for k in 0..steps {
        let t = k as f64 * DT;
        let u = ndi
            .step(t, &Observation::perfect(x, Input::zeros()))
            .expect("finite state");
        line(&mut out, "ndi", k, &u);
        x = plant(&model, &x, &u, t, wind);
    }

    let mut andi = Andi::new(model, AnyReference::default(), AndiSettings::default())
        .expect("default settings");
    andi.set_hover(&target).expect("finite");
    let mut ukf =
        WindUkf::new(model, WindUkfSettings::default(), State::zeros()).expect("default settings");
    let mut x = State::zeros();
    let mut applied = model.hover_input();
    for k in 0..steps {
        let t = k as f64 * DT;
        // a perfect sensor: the measurement is the plant state
        let u = andi
            .step(t, &Observation::perfect(x, applied))
            .expect("finite measurement");
        line(&mut out, "andi", k, &u);
        if k > 0 {
            ukf.predict(&applied).expect("finite thrusts");
        }
        ukf.update(&x).expect("finite measurement");
        let w = ukf.wind();
        let _ = writeln!(
            out,
            "ukf {k} 0 {:016x} {:016x} {:016x}",
            w[0].to_bits(),
            w[1].to_bits(),
            w[2].to_bits()
        );
        x = plant(&model, &x, &u, t, wind);
        applied = u;
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let which = args.first().map_or("figure8", String::as_str);
    let steps = |default: usize| {
        args.get(1)
            .map_or(Ok(default), |s| s.parse::<usize>())
            .unwrap_or_else(|e| {
                eprintln!("steps must be a number: {e}");
                std::process::exit(2)
            })
    };
    let log = match which {
        "figure8" => figure8(steps(1000)),
        "hover" => hover(steps(250)),
        _ => {
            eprintln!("usage: reference_log figure8|hover [steps]");
            std::process::exit(2)
        }
    };
    std::io::stdout()
        .write_all(log.as_bytes())
        .expect("write the log");
}
