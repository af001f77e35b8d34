//! The UKF's predict and update perform no heap allocation (counting allocator).

use quad_ctrl::estimation::SensorNoise;
use quad_ctrl::estimation::{MeasurementSet, WindModel, WindUkf, WindUkfSettings};
use quad_ctrl::sim::sensors::Sensors;
use quad_dyn::{Params, Quadrotor, State};

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

use common::count;

#[test]
fn wind_ukf_steps_allocate_nothing() {
    // the counter itself works
    let (v, n) = count(|| std::hint::black_box(Vec::<u8>::with_capacity(16)));
    assert!(n >= 1);
    drop(v);
    let model = Quadrotor::new(Params::default()).unwrap();
    for (set, wind_model) in MeasurementSet::ALL.into_iter().flat_map(|s| {
        [
            (s, WindModel::RandomWalk),
            (s, WindModel::INTEGRATED_DEFAULT),
        ]
    }) {
        let settings = WindUkfSettings {
            measurement: set,
            wind_model,
            ..WindUkfSettings::default()
        };
        let mut ukf = WindUkf::new(model, settings, State::zeros()).unwrap();
        let mut sensors = Sensors::new(&SensorNoise::default(), 0);
        let u = model.hover_input();
        let (_, n) = count(|| {
            for _ in 0..50 {
                let y = sensors.measure(&State::zeros());
                ukf.predict(&u).unwrap();
                ukf.predict_dt(&u, 0.01).unwrap();
                ukf.update(&y).unwrap();
                std::hint::black_box(ukf.wind());
                std::hint::black_box(ukf.covariance());
                std::hint::black_box(ukf.wind_rate());
            }
        });
        assert_eq!(n, 0, "{set:?}: {n} allocations in 50 steps");
        // error paths and the covariance recovery allocate nothing either
        let (_, n) = count(|| {
            let mut bad = State::zeros();
            bad[3] = f64::NAN;
            assert!(ukf.update(&bad).is_err());
            assert!(ukf.predict(&(u * f64::NAN)).is_err());
            ukf.set_covariance_unchecked(-1.0);
            ukf.predict(&u).unwrap();
            ukf.update(&State::zeros()).unwrap();
        });
        assert_eq!(n, 0, "{set:?}: {n} allocations on error/recovery paths");
        assert_eq!(ukf.recoveries(), 1);
    }
}
