//! Scenario S1 (the report's figure-8 in wind) with any controller.
//!
//! ```text
//! cargo run --release --example figure8 -- --ctrl andi
//! cargo run --release --example figure8 -- --ctrl mpc --horizon 50 --wind band --csv out.csv
//! cargo run --release --example figure8 -- --ctrl ndi --set max_tilt=0.9 --set kp=30
//! ```
//!
//! The controller is built by `quad_ctrl::factory` from the flags and every `--set
//! key=value` (the same option names as Python's `simulate`).
#![allow(clippy::print_stdout)]

use clap::{Parser, ValueEnum};
use quad_ctrl::control::mpc::Mpc;
use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue, Options, Setup};
use quad_ctrl::sim::{simulate, Scenario, SimResult, WindSpec};
use std::io::Write;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Ctrl {
    Lqr,
    Ndi,
    Andi,
    Mpc,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Meas {
    Full,
    Report,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Wind {
    None,
    Sine,
    Band,
    Noise,
}

/// Run scenario S1 (figure-8, A = 20 m, in the report's 5 N sine gust) and print a summary.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Controller.
    #[arg(long, value_enum, default_value = "andi")]
    ctrl: Ctrl,
    /// Simulated time (s).
    #[arg(long, default_value_t = 100.0)]
    duration: f64,
    /// Disturbance: none, the report's sine gust, band-limited random, or white force noise.
    #[arg(long, value_enum, default_value = "sine")]
    wind: Wind,
    /// Seed of every random source.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Control rate (Hz); 1000 / rate must be an integer (plant step 1 ms).
    #[arg(long, default_value_t = 50.0)]
    rate: f64,
    /// MPC horizon (steps).
    #[arg(long, default_value_t = 50)]
    horizon: usize,
    /// MPC without the vertical-speed constraint (the report's Table 4.1 configuration).
    #[arg(long)]
    no_state_constraints: bool,
    /// MPC with Clarabel on every step (no certified fast path).
    #[arg(long)]
    no_fast_path: bool,
    /// Offset-free MPC: the wind UKF's force estimate held over the prediction horizon.
    #[arg(long)]
    offset_free: bool,
    /// ANDI's measurement set: full (position, velocity, angles, rates) or the report's
    /// eq. 6.16 set (velocities and Euler rates; the wind is then not observable).
    #[arg(long, value_enum, default_value = "full")]
    measurement: Meas,
    /// Start time (s): the reference and the gust start at t0.
    #[arg(long, default_value_t = 0.0)]
    t0: f64,
    /// First-order rotor lag of the plant (s); 0 is the report's model.
    #[arg(long, default_value_t = 0.0)]
    motor_tau: f64,
    /// Hover at this point (x,y,z in m) instead of flying the figure-8.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    hover: Option<Vec<f64>>,
    /// Initial state, 12 comma-separated values (default: on the reference at t0).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    x0: Option<Vec<f64>>,
    /// Any controller option as key=value (repeatable), e.g. `--set max_tilt=0.9`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Write the whole log as CSV to this path.
    #[arg(long)]
    csv: Option<std::path::PathBuf>,
}

/// The controller's settings from the flags and the `--set` options, through the factory.
fn spec(args: &Args, setup: &Setup) -> Result<ControllerSpec, String> {
    let kind = match args.ctrl {
        Ctrl::Lqr => ControllerKind::Lqr,
        Ctrl::Ndi => ControllerKind::Ndi,
        Ctrl::Andi => ControllerKind::Andi,
        Ctrl::Mpc => ControllerKind::Mpc,
    };
    let mut o = Options::new();
    match kind {
        ControllerKind::Mpc => {
            o.insert(
                "horizon",
                OptValue::Int(i64::try_from(args.horizon).map_err(|e| e.to_string())?),
            );
            o.insert(
                "state_constraints",
                OptValue::Bool(!args.no_state_constraints),
            );
            o.insert("fast_path", OptValue::Bool(!args.no_fast_path));
            o.insert("offset_free", OptValue::Bool(args.offset_free));
        }
        ControllerKind::Andi => {
            let m = match args.measurement {
                Meas::Full => "full",
                Meas::Report => "report",
            };
            o.insert("measurement", OptValue::Str(m.into()));
        }
        _ => {}
    }
    for pair in &args.set {
        o.insert_assignment(pair).map_err(|e| e.to_string())?;
    }
    ControllerSpec::parse(kind, setup, o).map_err(|e| e.to_string())
}

fn write_csv(path: &std::path::Path, r: &SimResult) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    let s = [
        "x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r",
    ];
    write!(f, "t")?;
    for n in s {
        write!(f, ",{n}")?;
    }
    for n in s.iter().take(6) {
        write!(f, ",{n}_ref")?;
    }
    write!(f, ",u1,u2,u3,u4,rpm1,rpm2,rpm3,rpm4,wind_x,wind_y,wind_z")?;
    write!(
        f,
        ",wind_est_x,wind_est_y,wind_est_z,saturated,compute_time"
    )?;
    writeln!(f)?;
    let log = &r.log;
    for k in 0..log.t.len() {
        write!(f, "{}", log.t[k])?;
        for v in log.x[k].iter() {
            write!(f, ",{v}")?;
        }
        for v in log.x_ref[k].iter().take(6) {
            write!(f, ",{v}")?;
        }
        for v in log.u[k]
            .iter()
            .chain(log.rpm[k].iter())
            .chain(log.wind[k].iter())
        {
            write!(f, ",{v}")?;
        }
        match &log.wind_est {
            Some(w) => write!(f, ",{},{},{}", w[k][0], w[k][1], w[k][2])?,
            None => write!(f, ",,,")?,
        }
        writeln!(f, ",{},{}", u8::from(log.saturated[k]), log.compute_time[k])?;
    }
    f.flush()
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut sc = Scenario::s1();
    sc.duration = args.duration;
    sc.seed = args.seed;
    sc.control_rate = args.rate;
    sc.wind = match args.wind {
        Wind::None => WindSpec::None,
        Wind::Sine => WindSpec::Sine,
        Wind::Band => WindSpec::default_band(),
        Wind::Noise => WindSpec::default_noise(),
    };
    sc.t0 = args.t0;
    sc.motor_tau = args.motor_tau;
    if args.hover.as_ref().is_some_and(|h| h.len() != 3)
        || args.x0.as_ref().is_some_and(|x| x.len() != 12)
    {
        eprintln!("error: --hover takes 3 comma-separated values, --x0 takes 12");
        return ExitCode::from(2);
    }
    if let Some(h) = &args.hover {
        sc.reference = quad_dyn::AnyReference::Hover(quad_dyn::Hover {
            pos: quad_dyn::prelude::Vector3::new(h[0], h[1], h[2]),
            yaw: 0.0,
        });
    }
    use quad_dyn::Reference;
    sc.x0 = match &args.x0 {
        Some(v) => quad_dyn::State::from_column_slice(v),
        None if args.t0 > 0.0 || args.hover.is_some() => sc.reference.sample(sc.t0).state(),
        None => sc.x0,
    };
    if let Err(e) = sc.validate() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let setup = Setup::from_scenario(&sc);
    let spec = match spec(&args, &setup) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // The MPC is built concretely so that its solver statistics can be printed.
    let mut mpc_stats = None;
    let built = match spec {
        ControllerSpec::Mpc(s) => setup
            .model()
            .and_then(|m| Mpc::new(m, setup.reference, s))
            .map(|m| (None, Some(m))),
        other => other.build(&setup).map(|c| (Some(c), None)),
    };
    let (name, result) = match built {
        Ok((_, Some(mut mpc))) => {
            let r = simulate(&mut mpc, &sc);
            mpc_stats = Some((
                mpc.path_counts(),
                mpc.status_counts(),
                mpc.settings().horizon,
            ));
            ("mpc", r)
        }
        Ok((Some(mut c), _)) => {
            let r = simulate(c.as_mut(), &sc);
            (c.name(), r)
        }
        Ok((None, None)) => unreachable!("one of the two is built"),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let res = match result {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let m = &res.metrics;
    println!(
        "quadrs figure-8: ctrl={} duration={} s wind={:?} seed={} rate={} Hz",
        name, sc.duration, args.wind, sc.seed, sc.control_rate
    );
    println!();
    println!("| metric | x | y | z |");
    println!("|---|---|---|---|");
    println!(
        "| MSE (m^2) | {:.3e} | {:.3e} | {:.3e} |",
        m.mse[0], m.mse[1], m.mse[2]
    );
    println!(
        "| RMS (m) | {:.4} | {:.4} | {:.4} |",
        m.rms[0], m.rms[1], m.rms[2]
    );
    println!(
        "| max error (m) | {:.4} | {:.4} | {:.4} |",
        m.max_error[0], m.max_error[1], m.max_error[2]
    );
    println!();
    println!(
        "rotor speed range     : {:.1} .. {:.1} rpm",
        m.rpm_range.0, m.rpm_range.1
    );
    println!("time in saturation    : {:.2} s", m.saturation_time);
    println!(
        "max |vz|              : {:.3} m/s (requirement {})",
        m.max_abs_vz, sc.vz_limit
    );
    println!("control effort        : {:.2} N^2 s", m.control_effort);
    match m.wind_est_rms {
        Some(w) => println!("wind estimate RMS err : {w:.3} N (after t = 10 s)"),
        None => println!("wind estimate RMS err : n/a (controller estimates no wind)"),
    }
    println!(
        "compute time per step : median {:.1} us, max {:.1} us",
        m.compute_median * 1e6,
        m.compute_max * 1e6
    );
    println!(
        "controller errors     : {}, fallbacks: {}{}",
        res.controller_errors,
        res.fallbacks,
        match res.lost {
            Some(l) => format!(
                ", LOST at t = {:.2} s ({}): the run stopped there",
                l.t,
                l.reason.as_str()
            ),
            None => String::new(),
        }
    );
    let peak_tilt = res
        .log
        .x
        .iter()
        .map(quad_ctrl::control::envelope::tilt)
        .fold(0.0, f64::max);
    println!("peak tilt             : {peak_tilt:.3} rad");
    if let Some((paths, status, horizon)) = mpc_stats {
        println!(
            "MPC paths (N = {})    : unconstrained {}, active set {} ({} from the ADMM guess), Clarabel {} (fast share {:.1} %)",
            horizon,
            paths.unconstrained,
            paths.active_set,
            paths.admm,
            paths.clarabel,
            100.0 * paths.fast_share()
        );
        println!(
            "MPC status            : solved {}, shifted-plan fallback {}, LQR fallback {}",
            status.solved, status.fallback_shifted, status.fallback_lqr
        );
        let over = res.log.compute_time.iter().filter(|c| **c > 0.02).count();
        println!("steps over 20 ms      : {over}");
    }
    if let Some(path) = &args.csv {
        if let Err(e) = write_csv(path, &res) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(1);
        }
        println!("log written to {}", path.display());
    }
    if res.diverged {
        return ExitCode::from(1);
    }
    ExitCode::SUCCESS
}
