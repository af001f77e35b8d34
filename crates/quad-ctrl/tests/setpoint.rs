//! Settable references (a flight stack's setpoints): `set_hover` and `set_reference` give
//! the same commands, bit for bit, as a controller built with that reference.

use quad_ctrl::control::lqr::{Lqr, LqrSettings};
use quad_ctrl::control::mpc::{Mpc, MpcSettings};
use quad_ctrl::control::ndi::{Ndi, NdiSettings};
use quad_ctrl::{Controller, Observation};
use quad_dyn::prelude::*;

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

fn state() -> State {
    let mut x = State::zeros();
    x[0] = 1.0;
    x[1] = -0.5;
    x[2] = 9.0;
    x[3] = 0.3;
    x[6] = 0.05;
    x[7] = -0.04;
    x[9] = 0.1;
    x
}

#[test]
fn set_hover_equals_a_hover_reference() {
    let p = Vector3::new(2.0, -1.0, 10.0);
    let hover = AnyReference::Hover(Hover::new(p, 0.0).unwrap());
    let obs = Observation::perfect(state(), model().hover_input());
    let mut a = Mpc::new(model(), AnyReference::default(), MpcSettings::default()).unwrap();
    a.set_hover(&p).unwrap();
    let mut b = Mpc::new(model(), hover, MpcSettings::default()).unwrap();
    let mut c = Lqr::new(model(), AnyReference::default(), LqrSettings::default()).unwrap();
    c.set_hover(&p).unwrap();
    let mut d = Lqr::new(model(), hover, LqrSettings::default()).unwrap();
    let mut e = Ndi::new(model(), AnyReference::default(), NdiSettings::default()).unwrap();
    e.set_hover(&p).unwrap();
    let mut f = Ndi::new(model(), hover, NdiSettings::default()).unwrap();
    for k in 0..5 {
        let t = 3.0 + 0.02 * k as f64;
        assert_eq!(a.step(t, &obs).unwrap(), b.step(t, &obs).unwrap());
        assert_eq!(c.step(t, &obs).unwrap(), d.step(t, &obs).unwrap());
        assert_eq!(e.step(t, &obs).unwrap(), f.step(t, &obs).unwrap());
    }
    assert!(a.set_hover(&Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
}

/// Rows sampled from the figure-8 at `t + k dt`, set before each step, give the MPC's
/// figure-8 commands exactly (the QP reads position, velocity and yaw of each stage);
/// fewer rows hold the last one.
#[test]
fn set_reference_rows_equal_the_reference_they_sample() {
    let f8 = AnyReference::default();
    let s = MpcSettings {
        horizon: 20,
        ..MpcSettings::default()
    };
    let mut a = Mpc::new(model(), f8, s).unwrap();
    let mut b = Mpc::new(model(), AnyReference::default(), s).unwrap();
    let mut x = State::zeros();
    let m = model();
    let mut u = m.hover_input();
    for k in 0..50 {
        let t = 10.0 + 0.02 * k as f64;
        let rows: Vec<[f64; 7]> = (0..=20)
            .map(|i| {
                let r = f8.sample(t + i as f64 * s.dt);
                [
                    r.pos[0], r.pos[1], r.pos[2], r.vel[0], r.vel[1], r.vel[2], r.yaw,
                ]
            })
            .collect();
        b.set_reference(&rows).unwrap();
        let obs = Observation::perfect(x, u);
        let ua = a.step(t, &obs).unwrap();
        let ub = b.step(t, &obs).unwrap();
        assert_eq!(ua, ub, "step {k}");
        u = ua;
        for _ in 0..20 {
            x = rk4_step(&m, &x, &u, &Vector3::zeros(), 0.001);
        }
    }
    // one row: a hover point at it for every stage
    let mut c = Mpc::new(model(), f8, s).unwrap();
    c.set_reference(&[[1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0]])
        .unwrap();
    let mut d = Mpc::new(
        model(),
        AnyReference::Hover(Hover::new(Vector3::new(1.0, 2.0, 3.0), 0.0).unwrap()),
        s,
    )
    .unwrap();
    let obs = Observation::perfect(state(), m.hover_input());
    assert_eq!(c.step(0.0, &obs).unwrap(), d.step(0.0, &obs).unwrap());
    // more rows than N + 1, none, or non-finite: refused, nothing changed
    assert!(c.set_reference(&[[0.0; 7]; 22]).is_err());
    assert!(c.set_reference(&[]).is_err());
    assert!(c.set_reference(&[[f64::INFINITY; 7]]).is_err());
    assert_eq!(c.step(0.02, &obs).unwrap(), d.step(0.02, &obs).unwrap());
}
