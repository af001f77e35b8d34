//! Hover equilibrium, conservation laws of the free rigid body and a
//! closed-form vertical climb with drag.

use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;
use quad_dyn::{rk4_step, Input, Params, Quadrotor, State, StateExt};

proptest! {
    /// Rotors at m g / 4, at rest, level: zero derivative for any yaw and position.
    #[test]
    fn hover_is_an_equilibrium(yaw in -10.0..10.0f64, pos in prop::array::uniform3(-1e3..1e3f64)) {
        let m = Quadrotor::new(Params::default()).unwrap();
        let x = State::from_blocks(
            &Vector3::from_column_slice(&pos),
            &Vector3::zeros(),
            &Vector3::new(0.0, 0.0, yaw),
            &Vector3::zeros(),
        );
        let dx = m.derivative(&x, &m.hover_input(), &Vector3::zeros());
        prop_assert!(dx.norm() < 1e-12, "{:?}", dx);
        let x1 = rk4_step(&m, &x, &m.hover_input(), &Vector3::zeros(), 1e-3);
        prop_assert!((x1 - x).norm() < 1e-12);
    }
}

#[test]
fn hover_thrust_value() {
    let p = Params::default();
    // m g / 4 with Table 3.1: 0.468 * 9.81 / 4
    assert!((p.hover_thrust() - 1.147_77).abs() < 1e-12);
    let m = Quadrotor::new(p).unwrap();
    // any other uniform thrust is not an equilibrium: it climbs or sinks
    let dx = m.derivative(&State::zeros(), &(m.hover_input() * 1.1), &Vector3::zeros());
    assert!((dx[5] - 0.1 * p.g).abs() < 1e-12);
}

fn rot_zyx(eta: &Vector3<f64>) -> Matrix3<f64> {
    (Rotation3::from_axis_angle(&Vector3::z_axis(), eta[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), eta[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), eta[0]))
    .into_inner()
}

/// Body rates of R = Rz Ry Rx: [omega]_x = R^T R', R' by central differences
/// along the Euler-rate direction (independent of the crate's W).
fn body_rates(eta: &Vector3<f64>, etadot: &Vector3<f64>) -> Vector3<f64> {
    let h = 1e-6;
    let rdot = (rot_zyx(&(eta + etadot * h)) - rot_zyx(&(eta - etadot * h))) / (2.0 * h);
    let s = rot_zyx(eta).transpose() * rdot;
    Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
}

/// No drag, no thrust, gravity cancelled by an external force m g e3: a free
/// rigid body. Rotational energy 1/2 w^T I w, inertial angular momentum R I w and
/// linear momentum m v are conserved; the centre of mass moves in a straight line.
#[test]
fn free_rigid_body_conserves_energy_and_momenta() {
    let p = Params {
        drag: 0.0,
        ..Params::default()
    };
    let m = Quadrotor::new(p).unwrap();
    let inertia = Matrix3::from_diagonal(&Vector3::new(p.ix, p.iy, p.iz));
    let f_ext = Vector3::new(0.0, 0.0, p.mass * p.g);
    let u = Input::zeros();
    let pos0 = Vector3::new(1.0, 2.0, 3.0);
    let vel0 = Vector3::new(0.7, -0.4, 0.25);
    let mut x = State::from_blocks(
        &pos0,
        &vel0,
        &Vector3::new(0.3, -0.2, 0.5),
        &Vector3::new(1.2, -0.9, 4.0),
    );
    let invariants = |x: &State| {
        let (eta, rates) = (x.euler(), x.euler_rates());
        let w = body_rates(&eta, &rates);
        let energy = 0.5 * w.dot(&(inertia * w));
        let h = rot_zyx(&eta) * inertia * w;
        (energy, h, x.velocity() * p.mass)
    };
    let (e0, h0, p0) = invariants(&x);
    assert!(e0 > 0.05, "the body really spins: E = {e0}");
    let dt = 1e-3;
    let mut max_theta: f64 = 0.0;
    let (mut de, mut dh, mut dp) = (0.0f64, 0.0f64, 0.0f64);
    for k in 1..=2000 {
        x = rk4_step(&m, &x, &u, &f_ext, dt);
        max_theta = max_theta.max(x[7].abs());
        if k % 10 == 0 {
            let (e, h, pm) = invariants(&x);
            de = de.max((e - e0).abs() / e0);
            dh = dh.max((h - h0).norm() / h0.norm());
            dp = dp.max((pm - p0).norm());
        }
    }
    assert!(max_theta < 1.2, "stays away from gimbal lock: {max_theta}");
    // body_rates() uses central differences (error ~1e-11), RK4 at 1 ms adds ~1e-10
    assert!(de < 1e-8, "energy drift {de:e}");
    assert!(dh < 1e-8, "angular momentum drift {dh:e}");
    assert!(dp < 1e-12, "linear momentum drift {dp:e}");
    let t = 2.0;
    assert!((x.position() - (pos0 + vel0 * t)).norm() < 1e-11);
    // the attitude did move a lot: this is not a trivial check
    assert!((x.euler() - Vector3::new(0.3, -0.2, 0.5)).norm() > 1.0);
}

/// Level, uniform thrust T, drag A, no wind: m vz' = T - m g - A vz, so
/// vz(t) = c (1 - e^{-A t / m}), c = (T - m g) / A, z(t) = c (t - m/A (1 - e^{-A t/m})).
#[test]
fn vertical_climb_with_drag_closed_form() {
    let p = Params {
        drag: 0.2,
        ..Params::default()
    };
    let m = Quadrotor::new(p).unwrap();
    let thrust = 1.3 * p.mass * p.g;
    let u = Input::repeat(thrust / 4.0);
    let mut x = State::zeros();
    let dt = 1e-3;
    let n = 3000;
    for _ in 0..n {
        x = rk4_step(&m, &x, &u, &Vector3::zeros(), dt);
    }
    let t = n as f64 * dt;
    let c = (thrust - p.mass * p.g) / p.drag;
    let k = p.drag / p.mass;
    let vz = c * (1.0 - (-k * t).exp());
    let z = c * (t - (1.0 - (-k * t).exp()) / k);
    assert!((x[5] - vz).abs() < 1e-10, "{} vs {vz}", x[5]);
    assert!((x[2] - z).abs() < 1e-10, "{} vs {z}", x[2]);
    assert!(x
        .iter()
        .enumerate()
        .all(|(i, v)| i == 2 || i == 5 || v.abs() < 1e-14));
}
