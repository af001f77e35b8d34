//! Criterion benchmarks of the MPC step per horizon, on one fixed set of states recorded
//! at setup from a closed-loop figure-8 run in wind:
//! * `ctrl/mpc`: the Clarabel path on every step (q/b update + solve), issue 4;
//! * `ctrl/mpc_fast`: the default MPC, certified fast path with Clarabel behind it,
//!   issue 5. Both groups run on the same states in the same run, so the speedup is a
//!   ratio measured once.
//!
//! `cargo bench --bench mpc -- --warm-up-time 1 --measurement-time 3`
//! then `python3 scripts/check_budgets.py` (budgets in `benches/budgets.toml`).
//!
//! * `ctrl/mpc_hard`: the default MPC on the recorded hard states of issue 12
//!   (`benches/data/hard_states_N*.txt`, written by `examples/record_hard_states.rs`:
//!   the transients of the envelope study's named corner starts and seeded random
//!   starts, N = 50, 100, 200), replayed warm (a reset MPC at the start of each flight,
//!   then its states in order). Clarabel only on these states takes tens of ms per state
//!   at N = 200; its figures come from `record_hard_states -- measure`, or from this
//!   bench with `MPC_BENCH_HARD_CLARABEL=1` (group `ctrl/mpc_hard_clarabel`).
//!
//! Besides criterion's estimates (the mean time per step over the state cycle, per
//! sample), setup prints each horizon's per-state distribution (median, p99, worst)
//! from one timed pass over the recorded states (wall-clock).

#[path = "data/hard_states.rs"]
mod hard_states;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_ctrl::Controller;
use quad_dyn::{Quadrotor, State};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Horizons benchmarked.
const HORIZONS: [usize; 6] = [2, 10, 20, 50, 100, 200];

/// Consecutive states (every control step, so that the fast path's warm start sees
/// what it sees in flight) of the first 20 s of a closed-loop S1 run (figure-8, sine
/// wind, seed 0) with the MPC at N = 20, control + state constraints: the climb, where
/// the vz bound and rotor bounds are active, then the figure-8. Deterministic.
fn recorded_states() -> Vec<(f64, State)> {
    let sc = Scenario {
        duration: 20.0,
        ..Scenario::s1()
    };
    let model = Quadrotor::new(sc.params).expect("S1 parameters are valid");
    let settings = MpcSettings {
        horizon: 20,
        ..MpcSettings::default()
    };
    let mut mpc = Mpc::new(model, sc.reference, settings).expect("valid MPC settings");
    let run = simulate(&mut mpc, &sc).expect("S1 runs");
    run.log
        .t
        .iter()
        .copied()
        .zip(run.log.x.iter().copied())
        .collect()
}

/// Per-state distribution of one timed pass, next to criterion's estimates
/// (`target/criterion/<group>/<id>/per_state.json`), for `scripts/check_budgets.py`:
/// criterion's own estimate is the mean over the state cycle, the budgets of issue 5 are
/// medians over the states.
fn write_per_state(group: &str, n: usize, median_ms: f64, p99_ms: f64, worst_ms: f64, share: f64) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/criterion")
        .join(group.replace('/', "_"))
        .join(n.to_string());
    if std::fs::create_dir_all(&dir).is_ok() {
        let json = format!(
            "{{\"per_state_median_ms\": {median_ms}, \"per_state_p99_ms\": {p99_ms}, \"per_state_worst_ms\": {worst_ms}, \"fast_share\": {share}}}\n"
        );
        let _ = std::fs::write(dir.join("per_state.json"), json);
    }
}

fn bench_group(c: &mut Criterion, states: &[(f64, State)], group_name: &str, fast_path: bool) {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).expect("S1 parameters are valid");
    let mut group = c.benchmark_group(group_name);
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    for n in HORIZONS {
        let settings = MpcSettings {
            horizon: n,
            fast_path,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(model, sc.reference, settings).expect("valid MPC settings");
        // One timed pass over the states: per-state distribution, and the medians of the
        // steps the unconstrained certificate answered and of the others (the overall
        // median sits in one or the other population, so a change in their shares moves
        // it by their difference).
        let mut unconstrained_wall = Vec::with_capacity(states.len());
        let mut other_wall = Vec::with_capacity(states.len());
        let mut wall: Vec<f64> = states
            .iter()
            .map(|(t, x)| {
                let before = mpc.path_counts().unconstrained;
                let start = Instant::now();
                black_box(mpc.control(*t, x).expect("finite state"));
                let dt = start.elapsed().as_secs_f64();
                if mpc.path_counts().unconstrained > before {
                    unconstrained_wall.push(dt);
                } else {
                    other_wall.push(dt);
                }
                dt
            })
            .collect();
        wall.sort_by(|a, b| a.total_cmp(b));
        let pct = |p: f64| wall[((wall.len() - 1) as f64 * p).round() as usize] * 1e3;
        let median_ms = |v: &mut Vec<f64>| {
            v.sort_by(|a, b| a.total_cmp(b));
            v.get(v.len() / 2).map_or(f64::NAN, |d| d * 1e3)
        };
        let (unconstrained_median, other_median) = (
            median_ms(&mut unconstrained_wall),
            median_ms(&mut other_wall),
        );
        let paths = mpc.path_counts();
        println!(
            "{group_name} N={n}: {} states, fast-path share {:.1} % (unconstrained {}, active set {}, Clarabel {}), fallbacks {}, per-state median {:.4} ms, p99 {:.3} ms, worst {:.3} ms",
            states.len(),
            100.0 * paths.fast_share(),
            paths.unconstrained,
            paths.active_set,
            paths.clarabel,
            mpc.status_counts().fallbacks(),
            pct(0.5),
            pct(0.99),
            pct(1.0)
        );
        println!(
            "{group_name} N={n}: median of the unconstrained steps {unconstrained_median:.4} ms, of the others {other_median:.4} ms"
        );
        write_per_state(
            group_name,
            n,
            pct(0.5),
            pct(0.99),
            pct(1.0),
            paths.fast_share(),
        );
        let mut i = 0usize;
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let (t, x) = &states[i % states.len()];
                i += 1;
                black_box(mpc.control(*t, x).expect("finite state"))
            })
        });
    }
    group.finish();
}

/// Horizons of the recorded hard states.
const HARD_HORIZONS: [usize; 3] = [50, 100, 200];

/// The hard-state group: per horizon, one timed warm pass over the recorded flights
/// (per-state distribution, written for `scripts/check_budgets.py`), then criterion over
/// the same states in the same order (reset at each flight's first state).
fn bench_hard(c: &mut Criterion, group_name: &str, fast_path: bool) {
    let model = Quadrotor::new(Scenario::s1().params).expect("S1 parameters are valid");
    let mut group = c.benchmark_group(group_name);
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    for n in HARD_HORIZONS {
        let data = hard_states::load(n)
            .expect("benches/data/hard_states_N<N>.txt (record_hard_states -- record)");
        // (flight start?, t, x) in replay order
        let seq: Vec<(bool, f64, State)> = data
            .flights
            .iter()
            .flat_map(|f| {
                f.states
                    .iter()
                    .enumerate()
                    .map(|(i, (t, x))| (i == 0, *t, *x))
            })
            .collect();
        let settings = MpcSettings {
            horizon: n,
            fast_path,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(model, data.reference, settings).expect("valid MPC settings");
        let (mut fast, mut clarabel) = (0u64, 0u64);
        let mut wall: Vec<f64> = seq
            .iter()
            .map(|(first, t, x)| {
                if *first {
                    mpc.reset();
                }
                let before = mpc.path_counts().clarabel;
                let start = Instant::now();
                black_box(mpc.control(*t, x).expect("finite state"));
                let dt = start.elapsed().as_secs_f64();
                if mpc.path_counts().clarabel > before {
                    clarabel += 1;
                } else {
                    fast += 1;
                }
                dt
            })
            .collect();
        wall.sort_by(|a, b| a.total_cmp(b));
        let pct = |p: f64| wall[((wall.len() - 1) as f64 * p).round() as usize] * 1e3;
        let share = fast as f64 / (fast + clarabel).max(1) as f64;
        println!(
            "{group_name} N={n}: {} states in {} flights, fast path {fast} / Clarabel {clarabel} (share {:.1} %), per-state median {:.4} ms, p99 {:.3} ms, worst {:.3} ms",
            seq.len(),
            data.flights.len(),
            100.0 * share,
            pct(0.5),
            pct(0.99),
            pct(1.0)
        );
        write_per_state(group_name, n, pct(0.5), pct(0.99), pct(1.0), share);
        let mut i = 0usize;
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let (first, t, x) = &seq[i % seq.len()];
                i += 1;
                if *first {
                    mpc.reset();
                }
                black_box(mpc.control(*t, x).expect("finite state"))
            })
        });
    }
    group.finish();
}

fn bench_mpc(c: &mut Criterion) {
    let states = recorded_states();
    bench_group(c, &states, "ctrl/mpc_fast", true);
    bench_group(c, &states, "ctrl/mpc", false);
    bench_hard(c, "ctrl/mpc_hard", true);
    if std::env::var_os("MPC_BENCH_HARD_CLARABEL").is_some() {
        bench_hard(c, "ctrl/mpc_hard_clarabel", false);
    }
}

criterion_group!(benches, bench_mpc);
criterion_main!(benches);
