//! Criterion benches of the model's hot path: one derivative evaluation, one
//! RK4 plant step and one figure-8 sample.
//!
//! Run briefly with
//! `cargo bench --bench dynamics -- --warm-up-time 1 --measurement-time 2`.

use criterion::{criterion_group, criterion_main, Criterion};
use quad_dyn::prelude::*;
use std::hint::black_box;

/// A non-trivial, fixed flight state (tilted, rotating, moving).
fn bench_state() -> State {
    State::from_blocks(
        &Vector3::new(1.0, -2.0, 3.0),
        &Vector3::new(0.5, -0.3, 0.2),
        &Vector3::new(0.2, -0.15, 0.7),
        &Vector3::new(0.4, -0.6, 0.9),
    )
}

fn dynamics(c: &mut Criterion) {
    let model = Quadrotor::new(Params::default()).expect("default params are valid");
    let x = bench_state();
    let h = model.params().hover_thrust();
    let u = Input::new(1.1 * h, 0.9 * h, 1.05 * h, 0.95 * h);
    let wind = Vector3::new(2.0, -1.0, 0.5);
    let fig8 = Figure8::default();

    let mut group = c.benchmark_group("dyn");
    group.bench_function("derivative", |b| {
        b.iter(|| model.derivative(black_box(&x), black_box(&u), black_box(&wind)))
    });
    group.bench_function("rk4_step", |b| {
        b.iter(|| {
            rk4_step(
                &model,
                black_box(&x),
                black_box(&u),
                black_box(&wind),
                DEFAULT_PLANT_DT,
            )
        })
    });
    group.bench_function("figure8_sample", |b| {
        b.iter(|| fig8.sample(black_box(37.3)))
    });
    group.finish();
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
