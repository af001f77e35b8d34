//! The augmented process model and the `WindUkf` wrapper: exactness of the
//! structured propagation, agreement with the 1 ms plant, and input checks.

use nalgebra::{SMatrix, Vector3};
use quad_ctrl::estimation::ukf::{map_set, sigma_points, ProcessModel, SigmaPoints};
use quad_ctrl::estimation::SensorNoise;
use quad_ctrl::estimation::{
    AugState, AugmentedModel, BlockSigmas, IrwModel, IrwState, MeasurementSet, WindModel, WindUkf,
    WindUkfSettings, FACTOR_ORDER, FACTOR_ORDER_IRW, IDX_WIND, IDX_WIND_RATE, NZ, NZI,
};
use quad_ctrl::CtrlError;
use quad_dyn::{rk4_step, Params, Quadrotor, State};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

fn tilted_state() -> AugState {
    let mut z = AugState::zeros();
    let vals = [
        1.0, -2.0, 3.0, 0.5, -0.3, 0.2, 0.3, -0.2, 0.4, 0.5, -0.4, 0.3, 2.0, -1.0, 0.5,
    ];
    z.copy_from_slice(&vals);
    z
}

#[test]
fn structured_set_propagation_equals_point_by_point_rk4() {
    let am = AugmentedModel {
        model: model(),
        substeps: 1,
    };
    let u = am.model.hover_input() + quad_dyn::Input::new(0.1, -0.05, 0.2, 0.0);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for substeps in [1, 3] {
        let am = AugmentedModel { substeps, ..am };
        for _ in 0..10 {
            // a random covariance factored in FACTOR_ORDER, as WindUkf does
            let a = SMatrix::<f64, NZ, NZ>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
            let p = a * a.transpose() * 0.01 + SMatrix::<f64, NZ, NZ>::identity() * 1e-3;
            let o = FACTOR_ORDER;
            let pp = SMatrix::<f64, NZ, NZ>::from_fn(|i, j| p[(o[i], o[j])]);
            let lp = pp.cholesky().unwrap().unpack();
            let mut s = SMatrix::<f64, NZ, NZ>::zeros();
            for i in 0..NZ {
                for j in 0..NZ {
                    s[(o[i], j)] = lp[(i, j)];
                }
            }
            assert!((s * s.transpose() - p).amax() < 1e-12);
            let xs = sigma_points(&tilted_state(), &s, 4.0);
            let fast = am.propagate_set(&xs, &u, 0.02);
            let slow = map_set(&xs, |x| am.propagate(x, &u, 0.02));
            let d = (fast.plus - slow.plus)
                .amax()
                .max((fast.minus - slow.minus).amax())
                .max((fast.center - slow.center).amax());
            assert!(
                d < 1e-12,
                "substeps {substeps}: structured propagation differs by {d}"
            );
        }
    }
}

#[test]
fn one_rk4_step_per_control_period_matches_the_1ms_plant() {
    let m = model();
    let am = AugmentedModel {
        model: m,
        substeps: 1,
    };
    let z = tilted_state();
    let u = m.hover_input() * 1.3 + quad_dyn::Input::new(0.05, -0.05, 0.02, 0.0);
    let zf = am.propagate(&z, &u, 0.02);
    let mut x: State = z.fixed_rows::<12>(0).into_owned();
    let f = Vector3::new(z[IDX_WIND], z[IDX_WIND + 1], z[IDX_WIND + 2]);
    for _ in 0..20 {
        x = rk4_step(&m, &x, &u, &f, 1e-3);
    }
    let d = (zf.fixed_rows::<12>(0) - x).amax();
    assert!(d < 1e-6, "20 ms RK4 vs 20 x 1 ms: {d}");
    assert_eq!(zf.fixed_rows::<3>(IDX_WIND), z.fixed_rows::<3>(IDX_WIND));
}

#[test]
fn wind_ukf_rejects_non_finite_data_and_keeps_its_state() {
    let m = model();
    let mut ukf = WindUkf::new(m, WindUkfSettings::default(), State::zeros()).unwrap();
    ukf.predict(&m.hover_input()).unwrap();
    ukf.update(&State::from_element(0.01)).unwrap();
    let before = ukf.clone();
    let mut y = State::zeros();
    y[0] = f64::NAN;
    assert_eq!(
        ukf.update(&y),
        Err(CtrlError::NonFiniteObservation {
            what: "measurement"
        })
    );
    assert_eq!(ukf, before);
    let mut u = m.hover_input();
    u[2] = f64::INFINITY;
    assert_eq!(
        ukf.predict(&u),
        Err(CtrlError::NonFiniteObservation { what: "input" })
    );
    assert_eq!(ukf, before);
    assert!(ukf.predict_dt(&m.hover_input(), 0.0).is_err());
    assert!(ukf.predict_dt(&m.hover_input(), f64::NAN).is_err());
    assert_eq!(ukf, before);
    assert!(ukf.reset(&State::repeat(f64::NAN)).is_err());
    assert_eq!(ukf, before);

    // the report's set ignores the components it does not measure, NaN included
    let settings = WindUkfSettings {
        measurement: MeasurementSet::Report,
        ..WindUkfSettings::default()
    };
    let mut ukf = WindUkf::new(m, settings, State::zeros()).unwrap();
    let mut y = State::zeros();
    y[0] = f64::NAN;
    y[6] = f64::NAN;
    ukf.update(&y).unwrap();
    y[9] = f64::NAN;
    assert!(ukf.update(&y).is_err());
}

#[test]
fn predict_dt_at_the_nominal_period_equals_predict_and_reset_restores() {
    let m = model();
    let x0 = State::from_element(0.02);
    let mut a = WindUkf::new(m, WindUkfSettings::default(), x0).unwrap();
    let mut b = a.clone();
    let u = m.hover_input() * 1.1;
    a.predict(&u).unwrap();
    b.predict_dt(&u, 0.02).unwrap();
    assert_eq!(a.augmented_state(), b.augmented_state());
    assert!((a.covariance() - b.covariance()).amax() < 1e-15);
    // half period: Q halves, and the mean differs
    let mut c = WindUkf::new(m, WindUkfSettings::default(), x0).unwrap();
    c.predict_dt(&u, 0.01).unwrap();
    assert_ne!(c.augmented_state(), a.augmented_state());
    a.reset(&x0).unwrap();
    let fresh = WindUkf::new(m, WindUkfSettings::default(), x0).unwrap();
    assert_eq!(a, fresh);
    assert_eq!(fresh.state(), x0);
    assert_eq!(fresh.wind(), Vector3::zeros());
}

#[test]
fn settings_are_validated() {
    let m = model();
    let ok = WindUkfSettings::default();
    assert!(ok.validate().is_ok());
    assert_eq!(ok.measurement, MeasurementSet::Full);
    let bad = [
        WindUkfSettings { dt: 0.0, ..ok },
        WindUkfSettings { dt: f64::NAN, ..ok },
        WindUkfSettings { substeps: 0, ..ok },
        WindUkfSettings {
            sigma_points: SigmaPoints::Kappa { kappa: -20.0 },
            ..ok
        },
        WindUkfSettings {
            process_noise: BlockSigmas {
                wind: -1.0,
                ..ok.process_noise
            },
            ..ok
        },
        WindUkfSettings {
            initial_sigma: BlockSigmas {
                angle: 0.0,
                ..ok.initial_sigma
            },
            ..ok
        },
        WindUkfSettings {
            sensor_noise: SensorNoise {
                velocity: 0.0,
                ..SensorNoise::default()
            },
            ..ok
        },
    ];
    for s in bad {
        assert!(
            matches!(s.validate(), Err(CtrlError::InvalidSetting { .. })),
            "{s:?}"
        );
        assert!(WindUkf::new(m, s, State::zeros()).is_err());
    }
    // a zero sigma on a component the set does not measure is fine
    let s = WindUkfSettings {
        measurement: MeasurementSet::Report,
        sensor_noise: SensorNoise {
            position: 0.0,
            angle: 0.0,
            ..SensorNoise::default()
        },
        ..ok
    };
    assert!(WindUkf::new(m, s, State::zeros()).is_ok());
    assert!(WindUkf::new(m, ok, State::repeat(f64::INFINITY)).is_err());
    assert_eq!(
        MeasurementSet::from_name("report").unwrap(),
        MeasurementSet::Report
    );
    assert!(MeasurementSet::from_name("gps").is_err());
}

fn tilted_irw_state() -> IrwState {
    let mut z = IrwState::zeros();
    z.fixed_rows_mut::<NZ>(0).copy_from(&tilted_state());
    z.fixed_rows_mut::<3>(IDX_WIND_RATE)
        .copy_from(&Vector3::new(0.4, -0.7, 0.2));
    z
}

#[test]
fn irw_structured_set_propagation_equals_point_by_point_rk4() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for substeps in [1, 3] {
        let im = IrwModel {
            base: AugmentedModel {
                model: model(),
                substeps,
            },
        };
        let u = im.base.model.hover_input() + quad_dyn::Input::new(0.1, -0.05, 0.2, 0.0);
        for _ in 0..10 {
            let a = SMatrix::<f64, NZI, NZI>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
            let p = a * a.transpose() * 0.01 + SMatrix::<f64, NZI, NZI>::identity() * 1e-3;
            let o = FACTOR_ORDER_IRW;
            let pp = SMatrix::<f64, NZI, NZI>::from_fn(|i, j| p[(o[i], o[j])]);
            let lp = pp.cholesky().unwrap().unpack();
            let mut s = SMatrix::<f64, NZI, NZI>::zeros();
            for i in 0..NZI {
                for j in 0..NZI {
                    s[(o[i], j)] = lp[(i, j)];
                }
            }
            let xs = sigma_points(&tilted_irw_state(), &s, 4.0);
            let fast = im.propagate_set(&xs, &u, 0.02);
            let slow = map_set(&xs, |x| im.propagate(x, &u, 0.02));
            let d = (fast.plus - slow.plus)
                .amax()
                .max((fast.minus - slow.minus).amax())
                .max((fast.center - slow.center).amax());
            assert!(d < 1e-12, "substeps {substeps}: differs by {d}");
        }
    }
}

/// Against the 1 ms plant under the force ramp `F + D t` (sampled at each plant step's
/// midpoint): the period's mean force makes the velocity exact to the ramp's
/// curvature-free order; the force moves by `D dt`, the rate is held.
#[test]
fn irw_step_matches_the_1ms_plant_under_a_force_ramp() {
    let m = model();
    let im = IrwModel {
        base: AugmentedModel {
            model: m,
            substeps: 1,
        },
    };
    let z = tilted_irw_state();
    let u = m.hover_input() * 1.3 + quad_dyn::Input::new(0.05, -0.05, 0.02, 0.0);
    let zf = im.propagate(&z, &u, 0.02);
    let f0 = z.fixed_rows::<3>(IDX_WIND).into_owned();
    let d = z.fixed_rows::<3>(IDX_WIND_RATE).into_owned();
    let mut x: State = z.fixed_rows::<12>(0).into_owned();
    for k in 0..20 {
        let f = f0 + d * ((k as f64 + 0.5) * 1e-3);
        x = rk4_step(&m, &x, &u, &f, 1e-3);
    }
    let e = (zf.fixed_rows::<12>(0) - x).amax();
    assert!(e < 1e-6, "20 ms RK4 vs 20 x 1 ms: {e}");
    assert!((zf.fixed_rows::<3>(IDX_WIND) - (f0 + d * 0.02)).amax() < 1e-15);
    assert_eq!(zf.fixed_rows::<3>(IDX_WIND_RATE), d);
}

#[test]
fn wind_model_settings_are_validated_and_named() {
    let m = model();
    let ok = WindUkfSettings::integrated();
    assert!(ok.validate().is_ok());
    assert_eq!(ok.dim(), NZI);
    assert_eq!(WindUkfSettings::default().dim(), NZ);
    for (rate_noise, initial_rate_sigma) in [
        (0.0, 0.5),
        (0.1, -1.0),
        (f64::NAN, 0.5),
        (0.1, f64::INFINITY),
    ] {
        let s = WindUkfSettings {
            wind_model: WindModel::IntegratedRandomWalk {
                rate_noise,
                initial_rate_sigma,
            },
            ..ok
        };
        assert!(matches!(
            s.validate(),
            Err(CtrlError::InvalidSetting {
                name: "wind_model",
                ..
            })
        ));
        assert!(WindUkf::new(m, s, State::zeros()).is_err());
    }
    for w in [WindModel::RandomWalk, WindModel::INTEGRATED_DEFAULT] {
        assert_eq!(WindModel::from_name(w.name()).unwrap(), w);
    }
    assert!(WindModel::from_name("gauss").is_err());
    // the 18-state filter reports the [x; F] part, and its rate
    let mut f = WindUkf::new(m, ok, State::zeros()).unwrap();
    f.predict(&m.hover_input()).unwrap();
    f.update(&State::zeros()).unwrap();
    assert_eq!(f.augmented_state().len(), NZ);
    assert_eq!(f.covariance().nrows(), NZ);
    assert!(f.wind_rate().norm() < 1e-2 && f.is_finite());
}
