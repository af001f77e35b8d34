//! Criterion benches of NDI and ANDI: one controller step and a whole S1 run.
//!
//! `cargo bench --bench ndi -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::sensors::Sensors;
use quad_ctrl::sim::simulate;
use quad_ctrl::{Controller, Observation};
use quad_dyn::{Quadrotor, Reference, State};
use std::hint::black_box;

/// A state near the S1 reference at `t` with some attitude and rates.
fn near_reference(sc: &Scenario, t: f64) -> State {
    let r = sc.reference.sample(t);
    let mut x = State::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&(r.pos + r.pos * 1e-3));
    x.fixed_rows_mut::<3>(3).copy_from(&r.vel);
    x[6] = 0.05;
    x[7] = -0.1;
    x[9] = 0.1;
    x
}

fn benches(c: &mut Criterion) {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();

    let mut ndi = Ndi::new(model, sc.reference, NdiSettings::default()).unwrap();
    let x = near_reference(&sc, 30.0);
    let obs = Observation::perfect(x, model.hover_input());
    let mut t = 30.0;
    c.bench_function("ctrl/ndi_step", |b| {
        b.iter(|| {
            t += 0.02;
            black_box(ndi.step(black_box(t), black_box(&obs)).unwrap())
        })
    });

    let mut andi = Andi::new(model, sc.reference, AndiSettings::default()).unwrap();
    let mut sensors = Sensors::new(&sc.sensor_noise, 0);
    let mut t = 0.0;
    c.bench_function("ctrl/andi_step", |b| {
        b.iter(|| {
            // restart periodically so the filter stays near the reference state
            if t > 60.0 {
                andi.reset();
                t = 0.0;
            }
            let x = near_reference(&sc, t);
            let obs = Observation {
                state: x,
                measurement: sensors.measure(&x),
                last_input: model.hover_input(),
            };
            t += 0.02;
            black_box(andi.step(black_box(t), black_box(&obs)).unwrap())
        })
    });

    let mut group = c.benchmark_group("sim");
    group.sample_size(10);
    group.bench_function("s1_ndi", |b| {
        b.iter(|| {
            let mut ndi = Ndi::new(model, sc.reference, NdiSettings::default()).unwrap();
            black_box(simulate(&mut ndi, black_box(&sc)).unwrap().metrics)
        })
    });
    group.finish();
}

criterion_group!(ndi_benches, benches);
criterion_main!(ndi_benches);
