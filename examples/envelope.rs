//! The flight-envelope study (`quad_ctrl::studies::envelope`) from the command line.
//!
//! ```text
//! cargo run --release --example envelope -- --ctrl lqr --reference hover --starts 1000
//! cargo run --release --example envelope -- --ctrl mpc --set horizon=200 --reference figure8
//! cargo run --release --example envelope -- --ctrl mpc --set horizon=10 --reference figure8 --trace 610
//! ```
//!
//! Prints the recovery rate per kind of start, then every start that was not recovered.
#![allow(clippy::print_stdout)]

use clap::{Parser, ValueEnum};
use quad_ctrl::control::{Controller, Observation};
use quad_ctrl::factory::{build, Options, Setup};
use quad_ctrl::sim::{simulate_with, Cancel};
use quad_ctrl::studies::envelope::{envelope, fly, starts, EnvelopeSettings};
use quad_dyn::{AnyReference, Input};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Ref {
    Hover,
    Figure8,
}

/// Fly seeded hard starts and report which ones each controller recovers from.
#[derive(Debug, Parser)]
#[command(version, about)]
struct Args {
    /// Controller (lqr | ndi | andi | mpc | open_loop).
    #[arg(long, default_value = "lqr")]
    ctrl: String,
    /// Reference: a hover point at (0, 0, 10) m or the report's figure-8.
    #[arg(long, value_enum, default_value = "hover")]
    reference: Ref,
    /// Random starts.
    #[arg(long, default_value_t = 1000)]
    starts: usize,
    /// Leave out the named corner starts.
    #[arg(long)]
    no_corners: bool,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Rotor lag of the plant (s).
    #[arg(long, default_value_t = 0.0)]
    motor_tau: f64,
    /// Worker threads (default: one per core).
    #[arg(long)]
    workers: Option<usize>,
    /// Any controller option as key=value (repeatable), e.g. `--set horizon=200`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print every start that was not recovered.
    #[arg(long)]
    failures: bool,
    /// Fly only start INDEX (its number in the `--failures` list) and its nominal run,
    /// and print the trajectory every `--trace-every` seconds.
    #[arg(long, value_name = "INDEX")]
    trace: Option<usize>,
    /// Sampling period of `--trace` (s).
    #[arg(long, default_value_t = 0.5)]
    trace_every: f64,
}

/// A controller that records, per step, whether it fell back (its
/// [`Controller::fallback_count`] rose: for the MPC a deadline, work-budget or failed
/// step that applied the shifted plan or the LQR move).
struct Recording<'a> {
    inner: &'a mut dyn Controller,
    count: u64,
    fell_back: Vec<bool>,
}

impl Controller for Recording<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn step(&mut self, t: f64, obs: &Observation) -> Result<Input, quad_ctrl::CtrlError> {
        let u = self.inner.step(t, obs);
        let count = self.inner.fallback_count();
        self.fell_back.push(count > self.count);
        self.count = count;
        u
    }

    fn reset(&mut self) {
        self.inner.reset();
        self.count = 0;
    }

    fn fallback_count(&self) -> u64 {
        self.inner.fallback_count()
    }

    fn envelope(&self) -> quad_ctrl::control::EnvelopeState {
        self.inner.envelope()
    }
}

/// Fly start `index` and its nominal run and print both side by side, with the steps
/// that fell back and the slowest step of each printed interval.
fn trace(args: &Args, s: &EnvelopeSettings, index: usize) -> Result<(), String> {
    let all = starts(s);
    let start = all
        .get(index)
        .ok_or_else(|| format!("--trace {index}: the study has {} starts", all.len()))?;
    let fly_one = |st: &quad_ctrl::studies::envelope::Start| {
        let sc = s.scenario(st);
        let mut ctrl = build(&args.ctrl, &Setup::from_scenario(&sc), s.options.clone())
            .map_err(|e| e.to_string())?;
        let mut rec = Recording {
            inner: ctrl.as_mut(),
            count: 0,
            fell_back: Vec::new(),
        };
        let run = simulate_with(&mut rec, &sc, &Cancel::never()).map_err(|e| e.to_string())?;
        Ok::<_, String>((run, rec.fell_back))
    };
    let (run, fell_back) = fly_one(start)?;
    let (nominal, _) = fly_one(&s.nominal(start))?;
    let x = &start.x0;
    println!(
        "start #{index} {} t0={:.2} x0=[{:.2} {:.2} {:.2} | {:.2} {:.2} {:.2} | {:.2} {:.2} {:.2} | {:.2} {:.2} {:.2}]",
        start.kind.as_str(), start.t0,
        x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11]
    );
    let o = fly(&args.ctrl, s, start, &Cancel::never()).map_err(|e| e.to_string())?;
    println!(
        "recovered: {}{}; peak tilt {:.2} rad, after 1 s {:.2} rad; final error to nominal {:.2} m",
        o.recovered,
        o.failure
            .map(|f| format!(" ({})", f.name()))
            .unwrap_or_default(),
        o.peak_tilt,
        o.late_tilt,
        o.final_error
    );
    println!(
        "| t (s) | x y z (m) | vx vy vz (m/s) | tilt (rad) | yaw (rad) | err to ref (m) | err to nominal (m) | collective cmd (N) | fallback steps | slowest step (ms) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let every = (args.trace_every / 0.02).round().max(1.0) as usize;
    let log = &run.log;
    for i in (0..log.len()).step_by(every) {
        let (x, r) = (&log.x[i], &log.x_ref[i]);
        let tilt = (x[6].cos() * x[7].cos()).clamp(-1.0, 1.0).acos();
        let e_ref = ((x[0] - r[0]).powi(2) + (x[1] - r[1]).powi(2) + (x[2] - r[2]).powi(2)).sqrt();
        let e_nom = nominal.log.x.get(i).map_or(f64::NAN, |n| {
            ((x[0] - n[0]).powi(2) + (x[1] - n[1]).powi(2) + (x[2] - n[2]).powi(2)).sqrt()
        });
        // the steps from this row to the next printed one
        let span = i..(i + every).min(log.len());
        let fallbacks = fell_back
            .get(span.clone())
            .map_or(0, |f| f.iter().filter(|b| **b).count());
        let slowest = log.compute_time[span]
            .iter()
            .fold(0.0_f64, |a, b| a.max(*b));
        println!(
            "| {:.2} | {:.2} {:.2} {:.2} | {:.2} {:.2} {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} / {} | {:.2} |",
            log.t[i], x[0], x[1], x[2], x[3], x[4], x[5], tilt, x[8], e_ref, e_nom,
            log.u_cmd[i].sum(), fallbacks, every.min(log.len() - i), slowest * 1e3
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut options = Options::new();
    for pair in &args.set {
        if let Err(e) = options.insert_assignment(pair) {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    let mut s = EnvelopeSettings {
        starts: args.starts,
        corners: !args.no_corners,
        seed: args.seed,
        motor_tau: args.motor_tau,
        options,
        ..EnvelopeSettings::default()
    };
    if let Ref::Figure8 = args.reference {
        s.reference = AnyReference::default();
    }
    if let Some(index) = args.trace {
        return match trace(&args, &s, index) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(2)
            }
        };
    }
    let start = Instant::now();
    let r = match envelope(&args.ctrl, &s, args.workers, &Cancel::never()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let wall = start.elapsed().as_secs_f64();
    println!(
        "envelope: ctrl={} {} reference={:?} starts={} seed={} motor_tau={} ({:.1} s wall)",
        args.ctrl,
        args.set.join(" "),
        args.reference,
        r.outcomes.len(),
        args.seed,
        args.motor_tau,
        wall
    );
    println!();
    println!("| start kind | starts | excluded | recovered | rate |");
    println!("|---|---|---|---|---|");
    for k in r.summary() {
        println!(
            "| {} | {} | {} | {} | {:.1} % |",
            k.kind.as_str(),
            k.starts,
            k.excluded,
            k.recovered,
            100.0 * k.rate()
        );
    }
    println!(
        "| all | {} | | | {:.1} % |",
        r.outcomes.len(),
        100.0 * r.rate()
    );
    let times: Vec<f64> = r.outcomes.iter().filter_map(|o| o.recovery_time).collect();
    if !times.is_empty() {
        let mut t = times.clone();
        t.sort_by(f64::total_cmp);
        println!(
            "\nrecovery time: median {:.1} s, max {:.1} s; peak tilt max {:.2} rad, after 1 s {:.2} rad",
            t[t.len() / 2],
            t[t.len() - 1],
            r.outcomes.iter().map(|o| o.peak_tilt).fold(0.0, f64::max),
            r.outcomes.iter().map(|o| o.late_tilt).fold(0.0, f64::max)
        );
    }
    let failed: Vec<_> = r
        .outcomes
        .iter()
        .enumerate()
        .filter(|(_, o)| !o.recovered && !o.excluded)
        .collect();
    println!("not recovered: {}", failed.len());
    if args.failures {
        for (i, o) in failed {
            let x = &o.start.x0;
            println!(
                "  #{i} {} t0={:.1} x0=[{:.2} {:.2} {:.2} | {:.2} {:.2} {:.2} | {:.2} {:.2} {:.2} | {:.2} {:.2} {:.2}] {} peak tilt {:.2} late {:.2} final err {:.2}",
                o.start.kind.as_str(),
                o.start.t0,
                x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11],
                o.failure.map(|f| f.name()).unwrap_or_default(),
                o.peak_tilt,
                o.late_tilt,
                o.final_error
            );
        }
    }
    ExitCode::SUCCESS
}
