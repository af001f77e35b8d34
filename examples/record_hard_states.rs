//! Hard MPC states, recorded and replayed (issue 12).
//!
//! ```text
//! cargo run --release --example record_hard_states -- record [seconds] [random]
//! cargo run --release --example record_hard_states -- measure [N ...]
//! cargo run --release --example record_hard_states -- compare [N ...] [--control-only] [--no-ipm]
//! cargo run --release --example record_hard_states -- deadline [N:ms ...]
//! ```
//!
//! `record` flies, for each horizon N = 50, 100, 200, the named corner starts of the
//! envelope study (`quad_ctrl::studies::envelope`, default settings: hover at (0, 0, 10) m,
//! S1's gust) and the first `random` (default 4) of its seeded random starts, each for
//! `seconds` (default 2) of closed loop with `MpcSettings { horizon: N, ..default }`
//! (soft vz bound, tilt and rate bounds on), and writes every control instant `(t, x)` to
//! `benches/data/hard_states_N<N>.txt` (format: `benches/data/hard_states.rs`).
//! Deterministic: same code, same files.
//!
//! `measure` replays them in one run, per horizon: the default MPC (fast path with
//! Clarabel behind it) and Clarabel only on the recording's configuration (control +
//! state constraints), warm (a reset MPC at the start of each flight, then its states in
//! order, as in flight); the fast path also cold (a reset before every state) and on
//! control constraints only. It prints per-state median / p99 / worst step time
//! (`Mpc::control`; the thread's CPU time, `CLOCK_THREAD_CPUTIME_ID`, which
//! leaves out the time the thread waited for a core on a loaded machine; wall-clock
//! `Instant` where that file is missing), path counts, Clarabel's iterations
//! per call (deterministic: a machine-independent measure of the work) and fallbacks.
//!
//! `compare` replays them through the fast path and Clarabel alone side by side, per
//! solve path. `deadline` replays them warm with `MpcSettings::deadline` (default
//! 2 / 4 / 8 ms at N = 50 / 100 / 200, the hard-real-time issue's targets) beside an
//! MPC without one: wall-clock step times, the worst overrun, the steps that certified
//! in time and their first-move difference to the unlimited MPC.

#[path = "../benches/data/hard_states.rs"]
mod hard_states;

use hard_states::HardStates;
use quad_ctrl::control::mpc::fast::FastOutcome;
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_ctrl::sim::simulate;
use quad_ctrl::studies::envelope::{starts, EnvelopeSettings, StartKind};
use quad_ctrl::Controller;
use quad_dyn::{AnyReference, Quadrotor};
use std::fmt::Write as _;
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

const HORIZONS: [usize; 3] = [50, 100, 200];

fn record(seconds: f64, random: usize) -> Res<()> {
    let es = EnvelopeSettings {
        starts: random,
        ..EnvelopeSettings::default()
    };
    let AnyReference::Hover(h) = es.reference else {
        return Err("the envelope study's default reference is a hover point".into());
    };
    let all = starts(&es);
    for n in HORIZONS {
        let mut text = String::new();
        writeln!(
            text,
            "# hard MPC states (issue 12): `cargo run --release --example record_hard_states -- record {seconds} {random}`"
        )?;
        writeln!(
            text,
            "# horizon {n}, MpcSettings::default() otherwise (soft vz 1.5 m/s, tilt and rate bounds on);"
        )?;
        writeln!(
            text,
            "# envelope study defaults (seed 0, S1 gust), {random} random starts + the named corners, {seconds} s each"
        )?;
        writeln!(text, "# seq kind t x0..x11")?;
        writeln!(
            text,
            "reference {} {} {} {}",
            h.pos[0], h.pos[1], h.pos[2], h.yaw
        )?;
        let mut total = 0;
        let mut ri = 0;
        for (seq, st) in all.iter().enumerate() {
            let kind = if st.kind == StartKind::Random {
                ri += 1;
                format!("random{}", ri - 1)
            } else {
                st.kind.as_str().to_string()
            };
            let mut sc = es.scenario(st);
            sc.duration = seconds;
            let model = Quadrotor::new(sc.params)?;
            let settings = MpcSettings {
                horizon: n,
                ..MpcSettings::default()
            };
            let mut mpc = Mpc::new(model, sc.reference, settings)?;
            let run = simulate(&mut mpc, &sc)?;
            for (t, x) in run.log.t.iter().zip(run.log.x.iter()) {
                write!(text, "{seq} {kind} {t}")?;
                for v in x.iter() {
                    write!(text, " {v}")?;
                }
                writeln!(text)?;
                total += 1;
            }
            let p = mpc.path_counts();
            eprintln!(
                "N={n} {kind}: {} states, paths unconstrained {} active set {} clarabel {}, fallbacks {}",
                run.log.t.len(),
                p.unconstrained,
                p.active_set,
                p.clarabel,
                mpc.status_counts().fallbacks()
            );
        }
        let path = hard_states::path(n);
        std::fs::write(&path, text)?;
        eprintln!("wrote {total} states to {}", path.display());
    }
    Ok(())
}

fn stats(times: &mut [f64]) -> (f64, f64, f64) {
    times.sort_by(|a, b| a.total_cmp(b));
    let pct = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize] * 1e3;
    (pct(0.5), pct(0.99), pct(1.0))
}

fn measure(horizons: &[usize]) -> Res<()> {
    println!("| N | config | start | solver | states | median / p99 / worst (ms) | fast-path answers | Clarabel calls | Clarabel iterations per call: median / max | fallbacks |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // (config, state constraints, cold, fast path): the Clarabel-only replays are the
    // expensive ones (tens of ms per state at N = 200), so only the recording's own
    // configuration, warm, gets one.
    let runs = [
        ("control+state", true, false, true),
        ("control+state", true, false, false),
        ("control+state", true, true, true),
        ("control only", false, false, true),
    ];
    // MEASURE_RUNS=0,1 (indices into `runs`) limits the replays
    let only: Option<Vec<usize>> = std::env::var("MEASURE_RUNS")
        .ok()
        .map(|v| v.split(',').filter_map(|i| i.parse().ok()).collect());
    for &n in horizons {
        let data = hard_states::load(n)?;
        for (idx, (config, state_constraints, cold, fast_path)) in runs.into_iter().enumerate() {
            if only.as_ref().is_some_and(|o| !o.contains(&idx)) {
                continue;
            }
            let settings = MpcSettings {
                horizon: n,
                state_constraints,
                fast_path,
                ..MpcSettings::default()
            };
            let r = run_counts(&data, settings, cold)?;
            let mut t = r.times;
            let (med, p99, worst) = stats(&mut t);
            let mut its = r.clarabel_iterations;
            its.sort_unstable();
            let (its_med, its_max) = if its.is_empty() {
                (0, 0)
            } else {
                (its[its.len() / 2], its[its.len() - 1])
            };
            println!(
                "| {n} | {config} | {} | {} | {} | {med:.3} / {p99:.2} / {worst:.2} | {} | {} | {its_med} / {its_max} | {} |",
                if cold { "cold" } else { "warm" },
                if fast_path { "fast path" } else { "Clarabel only" },
                t.len(),
                r.fast,
                r.clarabel,
                r.fallbacks
            );
            if !r.declined.is_empty() {
                eprintln!(
                    "N={n} {config} cold={cold}: fast path declined {:?}",
                    r.declined
                );
            }
        }
    }
    Ok(())
}

struct Replay {
    /// Why the fast path declined, with counts.
    declined: std::collections::BTreeMap<String, u64>,
    times: Vec<f64>,
    fast: u64,
    clarabel: u64,
    clarabel_iterations: Vec<u32>,
    fallbacks: u64,
}

fn run_counts(data: &HardStates, settings: MpcSettings, cold: bool) -> Res<Replay> {
    let model = Quadrotor::new(quad_ctrl::sim::Scenario::s1().params)?;
    let mut mpc = Mpc::new(model, data.reference, settings)?;
    let mut clock = hard_states::ThreadClock::new();
    let mut r = Replay {
        declined: Default::default(),
        times: Vec::with_capacity(data.len()),
        fast: 0,
        clarabel: 0,
        clarabel_iterations: Vec::new(),
        fallbacks: 0,
    };
    for f in &data.flights {
        mpc.reset();
        for (t, x) in &f.states {
            if cold {
                mpc.reset();
            }
            let before = (mpc.path_counts(), mpc.status_counts());
            let (dt, u) = match clock.as_mut() {
                Some(c) => c.time(|| mpc.control(*t, x)),
                None => {
                    let start = Instant::now();
                    let u = mpc.control(*t, x);
                    (start.elapsed().as_secs_f64(), u)
                }
            };
            let u = u?;
            r.times.push(dt);
            if !u.iter().all(|v| v.is_finite()) {
                return Err("non-finite command".into());
            }
            let (p, s) = (mpc.path_counts(), mpc.status_counts());
            r.fast +=
                (p.unconstrained + p.active_set) - (before.0.unconstrained + before.0.active_set);
            if let Some(FastOutcome::Declined(why)) = mpc.last_fast_outcome() {
                *r.declined.entry(format!("{why:?}")).or_default() += 1;
            }
            if p.clarabel > before.0.clarabel {
                r.clarabel += 1;
                r.clarabel_iterations.push(mpc.qp_solution().iterations);
            }
            r.fallbacks += s.fallbacks() - before.1.fallbacks();
        }
    }
    Ok(r)
}

/// Replay the flights warm through the fast path and through Clarabel alone side by side
/// (the same QP at every state) and compare the commands where the fast path answered.
fn compare(horizons: &[usize], state_constraints: bool, ipm_max_iter: usize) -> Res<()> {
    use quad_ctrl::control::mpc::SolvePath;
    println!("| N | config | path | states | median / p99 / worst (ms) | max abs. first-move difference to Clarabel (N) | IPM iterations median / max |");
    println!("|---|---|---|---|---|---|---|");
    for &n in horizons {
        let data = hard_states::load(n)?;
        let model = Quadrotor::new(quad_ctrl::sim::Scenario::s1().params)?;
        let mut settings = MpcSettings {
            horizon: n,
            state_constraints,
            ..MpcSettings::default()
        };
        settings.fast.ipm_max_iter = ipm_max_iter;
        let mut fast = Mpc::new(model, data.reference, settings)?;
        let mut exact = Mpc::new(
            model,
            data.reference,
            MpcSettings {
                fast_path: false,
                ..settings
            },
        )?;
        // wall clock: run this on an idle machine
        let mut clock: Option<hard_states::ThreadClock> = None;
        let mut declined: std::collections::BTreeMap<String, u64> = Default::default();
        let mut by_path: std::collections::BTreeMap<&str, (Vec<f64>, f64, Vec<usize>)> =
            Default::default();
        let mut all = Vec::new();
        for f in &data.flights {
            fast.reset();
            exact.reset();
            for (t, x) in &f.states {
                let (dt, u) = match clock.as_mut() {
                    Some(c) => c.time(|| fast.control(*t, x)),
                    None => {
                        let start = Instant::now();
                        let u = fast.control(*t, x);
                        (start.elapsed().as_secs_f64(), u)
                    }
                };
                let u = u?;
                let ue = exact.control(*t, x)?;
                // the QP's first moves (the applied commands realize them at the real
                // attitude, which can magnify a difference)
                let path = fast.last_path();
                let err = match (
                    exact.last_status().as_str(),
                    fast.qp_move(),
                    exact.qp_move(),
                ) {
                    ("solved", Some(a), Some(b)) => (a - b).amax(),
                    _ => 0.0,
                };
                if !(u.iter().chain(ue.iter()).all(|v| v.is_finite())) {
                    return Err("non-finite command".into());
                }
                let e = by_path.entry(path.as_str()).or_default();
                e.0.push(dt);
                if path != SolvePath::Clarabel {
                    e.1 = e.1.max(err);
                }
                match fast.last_fast_outcome() {
                    Some(FastOutcome::InteriorPoint { iterations, .. }) => e.2.push(iterations),
                    Some(FastOutcome::Declined(why)) => {
                        *declined.entry(format!("{why:?}")).or_default() += 1
                    }
                    _ => {}
                }
                all.push(dt);
            }
        }
        let config = if state_constraints {
            "control+state"
        } else {
            "control only"
        };
        for (path, (mut t, err, mut its)) in
            by_path.into_iter().chain([("all", (all, 0.0, Vec::new()))])
        {
            let count = t.len();
            let (med, p99, worst) = stats(&mut t);
            its.sort_unstable();
            let its = if its.is_empty() {
                "-".to_string()
            } else {
                format!("{} / {}", its[its.len() / 2], its[its.len() - 1])
            };
            println!("| {n} | {config} | {path} | {count} | {med:.3} / {p99:.3} / {worst:.3} | {err:.2e} | {its} |");
        }
        if !declined.is_empty() {
            eprintln!("N={n} {config}: fast path declined {declined:?}");
        }
    }
    Ok(())
}

/// Replay the flights warm with `deadline` set (wall clock), beside an MPC without one
/// on the same states: per-state median / p99 / worst step time, the worst overrun of
/// the deadline, how many steps certified a plan in time, and the largest first-move
/// difference of those to the unlimited MPC's.
fn deadline(runs: &[(usize, f64)]) -> Res<()> {
    println!("| N | deadline (ms) | states | wall: median / p99 / worst (ms) | wall: worst overrun (ms) | thread CPU: median / p99 / worst (ms) | CPU: worst overrun (ms) | solved in time (unlimited MPC within the deadline) | status deadline | other fallbacks | max first-move difference of the solved to the unlimited MPC (N) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for &(n, ms) in runs {
        let data = hard_states::load(n)?;
        let model = Quadrotor::new(quad_ctrl::sim::Scenario::s1().params)?;
        let settings = MpcSettings {
            horizon: n,
            ..MpcSettings::default()
        };
        let mut limited = Mpc::new(
            model,
            data.reference,
            MpcSettings {
                deadline: ms * 1e-3,
                ..settings
            },
        )?;
        let mut exact = Mpc::new(model, data.reference, settings)?;
        let mut times = Vec::with_capacity(data.len());
        let mut cpu = Vec::with_capacity(data.len());
        let mut clock = hard_states::ThreadClock::new();
        let mut err: f64 = 0.0;
        let mut statuses: std::collections::BTreeMap<&str, u64> = Default::default();
        let mut unlimited_in_time = 0;
        for f in &data.flights {
            limited.reset();
            exact.reset();
            for (t, x) in &f.states {
                let start = Instant::now();
                let u = match clock.as_mut() {
                    Some(c) => {
                        let (dt, u) = c.time(|| limited.control(*t, x));
                        cpu.push(dt);
                        u
                    }
                    None => limited.control(*t, x),
                }?;
                times.push(start.elapsed().as_secs_f64());
                let (lo, hi) = limited.thrust_bounds();
                if !u.iter().all(|v| v.is_finite() && *v >= lo && *v <= hi) {
                    return Err(format!("command {u} outside the rotor box").into());
                }
                let start = Instant::now();
                exact.control(*t, x)?;
                if start.elapsed().as_secs_f64() <= ms * 1e-3 {
                    unlimited_in_time += 1;
                }
                *statuses.entry(limited.last_status().as_str()).or_default() += 1;
                if limited.last_status().as_str() == "solved" {
                    if let (Some(a), Some(b)) = (limited.qp_move(), exact.qp_move()) {
                        err = err.max((a - b).amax());
                    }
                }
            }
        }
        let count = |k: &str| statuses.get(k).copied().unwrap_or(0);
        let (med, p99, worst) = stats(&mut times);
        let cpu_stats = if cpu.len() == times.len() {
            let (m, p, w) = stats(&mut cpu);
            format!("{m:.3} / {p:.3} / {w:.3} | {:.3}", (w - ms).max(0.0))
        } else {
            "- | -".to_string()
        };
        println!(
            "| {n} | {ms} | {} | {med:.3} / {p99:.3} / {worst:.3} | {:.3} | {cpu_stats} | {} ({unlimited_in_time}) | {} | {} | {err:.2e} |",
            times.len(),
            (worst - ms).max(0.0),
            count("solved"),
            count("deadline"),
            times.len() as u64 - count("solved") - count("deadline")
        );
    }
    Ok(())
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("record") => {
            let seconds: f64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(2.0);
            let random: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(4);
            record(seconds, random)
        }
        Some("measure") => {
            let hs: Vec<usize> = args[2..]
                .iter()
                .map(|s| s.parse())
                .collect::<Result<_, _>>()?;
            measure(if hs.is_empty() { &HORIZONS } else { &hs })
        }
        Some("compare") => {
            let control_only = args.iter().any(|a| a == "--control-only");
            let ipm = if args.iter().any(|a| a == "--no-ipm") { 0 } else { 60 };
            let hs: Vec<usize> = args[2..]
                .iter()
                .filter(|a| !a.starts_with("--"))
                .map(|s| s.parse())
                .collect::<Result<_, _>>()?;
            compare(if hs.is_empty() { &HORIZONS } else { &hs }, !control_only, ipm)
        }
        Some("deadline") => {
            let mut runs = Vec::new();
            for a in &args[2..] {
                let (n, ms) = a.split_once(':').ok_or("deadline runs are N:ms, e.g. 50:2")?;
                runs.push((n.parse()?, ms.parse()?));
            }
            if runs.is_empty() {
                runs = vec![(50, 2.0), (100, 4.0), (200, 8.0)];
            }
            deadline(&runs)
        }
        _ => Err(
            "usage: record_hard_states record [seconds] [random] | measure [N ...] | compare [N ...] [--control-only] [--no-ipm] | deadline [N:ms ...]"
                .into(),
        ),
    }
}
