//! Parameter validation: every invalid value is a typed error, never a model.

use quad_dyn::{DynError, Mixer, Params, Quadrotor};

fn with(name: &str, v: f64) -> Params {
    let mut p = Params::default();
    match name {
        "mass" => p.mass = v,
        "arm" => p.arm = v,
        "ix" => p.ix = v,
        "iy" => p.iy = v,
        "iz" => p.iz = v,
        "kf" => p.kf = v,
        "km" => p.km = v,
        "drag" => p.drag = v,
        "g" => p.g = v,
        _ => unreachable!(),
    }
    p
}

#[test]
fn defaults_are_table_3_1() {
    let p = Params::default();
    assert_eq!(
        (p.mass, p.arm, p.ix, p.iy, p.iz, p.kf, p.km, p.drag, p.g),
        (0.468, 0.225, 4.856e-3, 4.865e-3, 8.801e-3, 2.980e-3, 1.490e-3, 0.01, 9.81)
    );
    p.validate().unwrap();
}

#[test]
fn strictly_positive_fields_reject_bad_values() {
    for name in ["mass", "arm", "ix", "iy", "iz", "kf", "g"] {
        for v in [0.0, -1.0, -1e-9, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let p = with(name, v);
            match p.validate() {
                Err(DynError::InvalidParam { name: n, .. }) => assert_eq!(n, name),
                other => panic!("{name} = {v}: {other:?}"),
            }
            assert!(
                matches!(Quadrotor::new(p), Err(DynError::InvalidParam { name: n, .. }) if n == name),
                "{name} = {v}"
            );
            assert!(Mixer::new(&p).is_err());
        }
        assert!(with(name, 1e-6).validate().is_ok());
    }
}

#[test]
fn non_negative_fields() {
    for name in ["km", "drag"] {
        // zero is physical (no yaw authority / no drag)
        assert!(Quadrotor::new(with(name, 0.0)).is_ok());
        for v in [-1e-9, f64::NAN, f64::INFINITY] {
            let p = with(name, v);
            assert!(
                matches!(p.validate(), Err(DynError::InvalidParam { name: n, .. }) if n == name),
                "{name} = {v}"
            );
            assert!(Quadrotor::new(p).is_err());
        }
    }
}

#[test]
fn error_message_names_the_field() {
    let e = Quadrotor::new(with("iy", -2.0)).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("iy") && msg.contains("-2"), "{msg}");
}
