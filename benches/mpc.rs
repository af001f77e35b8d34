//! Criterion benchmark of the MPC step (q/b update + Clarabel solve) per horizon, on a
//! fixed set of states recorded at setup from a closed-loop figure-8 run in wind.
//!
//! `cargo bench --bench mpc -- --warm-up-time 1 --measurement-time 3`
//! then `python3 scripts/check_budgets.py` (budgets in `benches/budgets.toml`).
//!
//! Besides criterion's estimates (the mean time per step over the state cycle, per
//! sample), setup prints each horizon's per-state distribution (median, p99, worst)
//! from one timed pass over the recorded states, in wall-clock time and in the thread's
//! on-CPU time (Linux `/proc/thread-self/schedstat`), which is what the step costs when
//! the machine is shared and the thread gets descheduled.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use quad_ctrl::mpc::{Mpc, MpcSettings};
use quad_ctrl::scenario::Scenario;
use quad_ctrl::sim::simulate;
use quad_dyn::{Quadrotor, State};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Horizons benchmarked.
const HORIZONS: [usize; 6] = [2, 10, 20, 50, 100, 200];

/// States of a closed-loop S1 run (figure-8, sine wind, seed 0) with the MPC at N = 20,
/// control + state constraints: every 4th step of the climb (first 4 s, vz bound and
/// rotor bounds active) and every 20th step up to 40 s. Deterministic.
fn recorded_states() -> Vec<(f64, State)> {
    let sc = Scenario {
        duration: 40.0,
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
        .zip(&run.log.x)
        .enumerate()
        .filter(|(i, (t, _))| if **t < 4.0 { i % 4 == 0 } else { i % 20 == 0 })
        .map(|(_, (t, x))| (*t, *x))
        .collect()
}

/// On-CPU time of the calling thread (s), from `/proc/thread-self/schedstat`
/// (first field, ns); `None` where unavailable.
fn thread_cpu_time() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn bench_mpc(c: &mut Criterion) {
    let states = recorded_states();
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).expect("S1 parameters are valid");
    let mut group = c.benchmark_group("ctrl/mpc");
    group.sample_size(10);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(3));
    for n in HORIZONS {
        let settings = MpcSettings {
            horizon: n,
            ..MpcSettings::default()
        };
        let mut mpc = Mpc::new(model, sc.reference, settings).expect("valid MPC settings");
        // One timed pass over the states: per-state distribution (wall, on-CPU).
        let mut wall = Vec::with_capacity(states.len());
        let mut cpu = Vec::with_capacity(states.len());
        for (t, x) in &states {
            let c0 = thread_cpu_time();
            let start = Instant::now();
            black_box(mpc.control(*t, x).expect("finite state"));
            wall.push(start.elapsed().as_secs_f64());
            if let (Some(a), Some(b)) = (c0, thread_cpu_time()) {
                cpu.push(b - a);
            }
        }
        let stats = |v: &mut Vec<f64>| {
            if v.is_empty() {
                return "n/a".to_string();
            }
            v.sort_by(|a, b| a.total_cmp(b));
            let pct = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize] * 1e3;
            format!(
                "median {:.3} ms, p99 {:.3} ms, worst {:.3} ms",
                pct(0.5),
                pct(0.99),
                pct(1.0)
            )
        };
        println!(
            "ctrl/mpc N={n}: {} states, fallbacks {} | wall: {} | on-CPU: {}",
            states.len(),
            mpc.status_counts().fallbacks(),
            stats(&mut wall),
            stats(&mut cpu)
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

criterion_group!(benches, bench_mpc);
criterion_main!(benches);
