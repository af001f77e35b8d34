//! `Ndi::step` and `Andi::step` perform no heap allocation after construction (counting
//! global allocator), over 15 s of S1 with a few bad observations.

use quad_ctrl::control::andi::{Andi, AndiSettings};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::sim::scenario::Scenario;
use quad_ctrl::sim::sensors::Sensors;
use quad_ctrl::{Controller, Observation};
use quad_dyn::prelude::*;

mod common;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

/// Fly `ctrl` through 15 s of S1 and assert that its steps allocated nothing.
fn fly_s1_and_count(ctrl: &mut dyn Controller) {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    let mut disturbance = sc.wind.build(sc.seed).unwrap();
    let mut sensors = Sensors::new(&sc.sensor_noise, sc.seed);
    let mut x = sc.x0;
    let mut u = model.hover_input();
    let mut during = 0u64;
    // 15 s of S1 (past the first wind peak), plus a few bad observations
    for k in 0..750 {
        let t = k as f64 * 0.02;
        let mut obs = Observation {
            state: x,
            measurement: sensors.measure(&x),
            last_input: u,
        };
        if k % 100 == 50 {
            obs.state[1] = f64::NAN;
            obs.measurement[1] = f64::NAN;
        }
        let (r, n) = common::count(|| ctrl.step(t, &obs));
        during += n;
        if let Ok(cmd) = r {
            u = sc.limits.saturate(&sc.params, &cmd).0;
        }
        for i in 0..20 {
            let f = disturbance.step_force(t + i as f64 * 1e-3);
            x = rk4_step(&model, &x, &u, &f, 1e-3);
        }
    }
    assert_eq!(during, 0, "allocations inside step");
    // the counter does see allocations on this thread
    let (v, n) = common::count(|| std::hint::black_box(vec![1u8; 16]));
    drop(v);
    assert!(n > 0);
    assert!((x.position() - sc.reference.sample(15.0).pos).norm() < 0.5);
}

#[test]
fn ndi_step_is_allocation_free() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    let mut ctrl = Ndi::new(model, sc.reference, NdiSettings::default()).unwrap();
    fly_s1_and_count(&mut ctrl);
}

#[test]
fn andi_step_is_allocation_free() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    let mut ctrl = Andi::new(model, sc.reference, AndiSettings::default()).unwrap();
    fly_s1_and_count(&mut ctrl);
}
