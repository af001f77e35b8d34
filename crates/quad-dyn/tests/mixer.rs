//! Mixer against an independent geometric derivation, its inverse, and rotor limits.

use nalgebra::{Vector3, Vector4};
use proptest::prelude::*;
use quad_dyn::{DynError, Input, Mixer, Params, RotorLimits};

/// `[T, Mx, My, Mz]` from rotor positions (+l,0), (0,-l), (-l,0), (0,+l): each
/// rotor pushes `f e3` at `r` (moment `r x F`) and its drag torque on the body
/// opposes its spin, `-s (Km/Kf) f e3`, s = +1 for the CCW rotors 1 and 3.
fn wrench_geometric(p: &Params, u: &Input) -> Vector4<f64> {
    let l = p.arm;
    let r = [
        Vector3::new(l, 0.0, 0.0),
        Vector3::new(0.0, -l, 0.0),
        Vector3::new(-l, 0.0, 0.0),
        Vector3::new(0.0, l, 0.0),
    ];
    let ccw = [1.0, -1.0, 1.0, -1.0];
    let mut w = Vector4::zeros();
    for i in 0..4 {
        let f = Vector3::new(0.0, 0.0, u[i]);
        let m = r[i].cross(&f) - Vector3::z() * (ccw[i] * p.km / p.kf * u[i]);
        w += Vector4::new(u[i], m.x, m.y, m.z);
    }
    w
}

proptest! {
    #[test]
    fn wrench_matches_rotor_geometry(u in prop::array::uniform4(-5.0..5.0f64),
                                     arm in 0.05..1.0f64, km in 0.0..0.01f64) {
        let p = Params { arm, km, ..Params::default() };
        let mix = Mixer::new(&p).unwrap();
        let u = Input::from_column_slice(&u);
        let w = mix.wrench(&u);
        prop_assert!((w - wrench_geometric(&p, &u)).norm() < 1e-12);
    }

    #[test]
    fn inverse_round_trips(u in prop::array::uniform4(-5.0..5.0f64),
                           w in prop::array::uniform4(-5.0..5.0f64)) {
        let mix = Mixer::new(&Params::default()).unwrap();
        let u = Input::from_column_slice(&u);
        let w = Vector4::from_column_slice(&w);
        prop_assert!((mix.thrusts(&mix.wrench(&u)) - u).norm() < 1e-12);
        prop_assert!((mix.wrench(&mix.thrusts(&w)) - w).norm() < 1e-12);
    }
}

#[test]
fn inverse_is_exact() {
    let mix = Mixer::new(&Params::default()).unwrap();
    let e = (mix.matrix * mix.inverse - nalgebra::Matrix4::identity())
        .abs()
        .max();
    assert!(e < 1e-15, "{e:e}");
    let e = (mix.inverse * mix.matrix - nalgebra::Matrix4::identity())
        .abs()
        .max();
    assert!(e < 1e-15, "{e:e}");
}

#[test]
fn pure_moments_from_differential_thrust() {
    let p = Params::default();
    let mix = Mixer::new(&p).unwrap();
    // more thrust on rotor 4 (left, +y) rolls right-side down: +Mx
    let w = mix.wrench(&Input::new(0.0, 0.0, 0.0, 1.0));
    assert!((w - Vector4::new(1.0, p.arm, 0.0, p.yaw_ratio())).norm() < 1e-15);
    // rotor 1 (front, +x) pitches nose up: -My (y to the left, z up)
    let w = mix.wrench(&Input::new(1.0, 0.0, 0.0, 0.0));
    assert!((w - Vector4::new(1.0, 0.0, -p.arm, -p.yaw_ratio())).norm() < 1e-15);
}

#[test]
fn rotor_limits_are_speed_ratios() {
    let p = Params::default();
    let lim = RotorLimits::default();
    lim.validate().unwrap();
    let h = p.hover_thrust();
    assert!((lim.thrust_min(&p) - 0.0625 * h).abs() < 1e-15);
    assert!((lim.thrust_max(&p) - 3.0625 * h).abs() < 1e-15);
    // f = Kf w^2: the thrust bounds correspond to 0.25x and 1.75x the hover speed
    let ws = p.hover_speed();
    assert!((p.rotor_speed(lim.thrust_max(&p)) - 1.75 * ws).abs() < 1e-12);
    assert!((p.rotor_speed(lim.thrust_min(&p)) - 0.25 * ws).abs() < 1e-12);
    assert!((p.kf * ws * ws - h).abs() < 1e-15);
    assert!((p.rotor_rpm(h) - ws * 60.0 / (2.0 * core::f64::consts::PI)).abs() < 1e-12);

    let (u, clamped) = lim.saturate(&p, &Input::new(-1.0, 100.0, f64::NAN, h));
    assert!(clamped);
    assert_eq!(u, Input::new(lim.thrust_min(&p), lim.thrust_max(&p), h, h));
    let (u, clamped) = lim.saturate(&p, &Input::repeat(h));
    assert!(!clamped);
    assert_eq!(u, Input::repeat(h));
}

#[test]
fn invalid_rotor_limits_are_rejected() {
    for (lo, hi) in [
        (-0.1, 1.0),
        (1.0, 1.0),
        (1.2, 1.0),
        (f64::NAN, 1.0),
        (0.2, f64::INFINITY),
    ] {
        let lim = RotorLimits {
            min_speed_ratio: lo,
            max_speed_ratio: hi,
        };
        assert!(
            matches!(lim.validate(), Err(DynError::InvalidArgument { .. })),
            "({lo}, {hi})"
        );
    }
}
