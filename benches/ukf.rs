//! Criterion benches of the wind-estimating UKF: `est/ukf_predict_update` is one
//! control step of the 15-state [`WindUkf`] (predict over 20 ms with 31 RK4
//! propagations, then the 12-component update), with seeded noisy measurements.

use criterion::{criterion_group, criterion_main, Criterion};
use quad_ctrl::estimation::SensorNoise;
use quad_ctrl::estimation::{MeasurementSet, WindUkf, WindUkfSettings};
use quad_ctrl::sim::sensors::Sensors;
use quad_dyn::{Params, Quadrotor, State};
use std::hint::black_box;

fn bench_ukf(c: &mut Criterion) {
    let model = Quadrotor::new(Params::default()).expect("default parameters");
    let mut group = c.benchmark_group("est");
    for set in MeasurementSet::ALL {
        let settings = WindUkfSettings {
            measurement: set,
            ..WindUkfSettings::default()
        };
        let x0 = State::zeros();
        let mut ukf = WindUkf::new(model, settings, x0).expect("default settings");
        let mut sensors = Sensors::new(&SensorNoise::default(), 0);
        let u = model.hover_input();
        let name = match set {
            MeasurementSet::Full => "ukf_predict_update".to_string(),
            MeasurementSet::Report => "ukf_predict_update_report".to_string(),
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let y = sensors.measure(&x0);
                ukf.predict(black_box(&u)).expect("finite input");
                ukf.update(black_box(&y)).expect("finite measurement");
                black_box(ukf.wind())
            })
        });
    }
    let settings = WindUkfSettings::default();
    let mut ukf = WindUkf::new(model, settings, State::zeros()).expect("default settings");
    let u = model.hover_input();
    group.bench_function("ukf_predict", |b| {
        b.iter(|| {
            ukf.predict(black_box(&u)).expect("finite input");
            black_box(ukf.wind())
        })
    });
    group.finish();
}

criterion_group!(benches, bench_ukf);
criterion_main!(benches);
