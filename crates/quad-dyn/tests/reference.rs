//! The figure-8 and hover references: analytic derivatives against finite
//! differences, the start point, boundedness, the lemniscate identity and the
//! report's original eq. 3.1 behaviour near t = 0.

use core::f64::consts::PI;
use nalgebra::Vector3;
use quad_dyn::{AnyReference, DynError, Figure8, Hover, Reference};

#[test]
fn velocity_and_acceleration_match_finite_differences() {
    let f = Figure8::default();
    let h = 1e-4;
    let mut t = 0.05;
    while t < 120.0 {
        let p = f.sample(t);
        let (pp, pm) = (f.sample(t + h), f.sample(t - h));
        let vel_fd = (pp.pos - pm.pos) / (2.0 * h);
        let acc_fd = (pp.vel - pm.vel) / (2.0 * h);
        let acc_fd2 = (pp.pos - p.pos * 2.0 + pm.pos) / (h * h);
        assert!(
            (p.vel - vel_fd).norm() < 1e-7,
            "t {t}: vel {:e}",
            (p.vel - vel_fd).norm()
        );
        assert!(
            (p.acc - acc_fd).norm() < 1e-7,
            "t {t}: acc {:e}",
            (p.acc - acc_fd).norm()
        );
        assert!(
            (p.acc - acc_fd2).norm() < 1e-4,
            "t {t}: acc2 {:e}",
            (p.acc - acc_fd2).norm()
        );
        assert_eq!(p.yaw, 0.0);
        t += 0.173;
    }
    // non-default parameters too
    let g = Figure8::new(5.0, 1.3, 0.7).unwrap();
    for k in 1..500 {
        let t = 0.011 * k as f64;
        let (pp, pm) = (g.sample(t + h), g.sample(t - h));
        let p = g.sample(t);
        assert!((p.vel - (pp.pos - pm.pos) / (2.0 * h)).norm() < 1e-7 * p.vel.norm().max(1.0));
        let e = (p.acc - (pp.vel - pm.vel) / (2.0 * h)).norm();
        assert!(e < 1e-7 * p.acc.norm().max(1.0), "t {t}: {e:e}");
    }
}

/// At t = 0: s = -pi/2, so L_x = cos s / (1 + sin^2 s) = 0 and L_y = 0, and the
/// ramp r = 1 - e^{-t/tau} = 0. By hand: r'(0) = 1/tau, r''(0) = -1/tau^2,
/// dL_x/ds(-pi/2) = 1/2, dL_y/ds(-pi/2) = -1/2. Hence
/// pos = 0, vel = (0, 0, A/tau), acc = (A w/tau, -A w/tau, -A/tau^2).
/// The reference starts at the origin but climbs at A/tau = 2 m/s: it does
/// **not** start at rest.
#[test]
fn start_point_closed_form() {
    let (a, w, tau) = (20.0, 2.0 * PI / 20.0, 10.0);
    let p = Figure8::default().sample(0.0);
    assert!(p.pos.norm() < 1e-15);
    assert!((p.vel - Vector3::new(0.0, 0.0, a / tau)).norm() < 1e-14);
    let acc = Vector3::new(a * w / tau, -a * w / tau, -a / (tau * tau));
    assert!((p.acc - acc).norm() < 1e-14, "{:?}", p.acc);
}

#[test]
fn bounded_for_all_time() {
    let f = Figure8::default();
    let a = f.amplitude;
    for k in 0..200_000 {
        let t = k as f64 * 0.01;
        let p = f.sample(t);
        assert!(p
            .pos
            .iter()
            .chain(p.vel.iter())
            .chain(p.acc.iter())
            .all(|v| v.is_finite()));
        // |cos s / (1 + sin^2 s)| <= 1, |sin s cos s / (1 + sin^2 s)| <= 1/(2 sqrt 2)
        assert!(p.pos.x.abs() <= a + 1e-12);
        assert!(p.pos.y.abs() <= a / (2.0 * 2f64.sqrt()) + 1e-9);
        assert!(p.pos.z >= 0.0 && p.pos.z <= a);
        assert!(p.vel.norm() < 10.0 && p.acc.norm() < 10.0);
    }
}

/// Once the ramp has settled, (x, y) lie on the lemniscate of Bernoulli
/// (x^2 + y^2)^2 = A^2 (x^2 - y^2), with period 2 pi / w, and z = A.
#[test]
fn settles_on_the_lemniscate() {
    let f = Figure8::default();
    let a = f.amplitude;
    let period = 2.0 * PI / f.omega;
    for k in 0..400 {
        let t = 300.0 + 0.05 * k as f64;
        let p = f.sample(t);
        let (x, y) = (p.pos.x, p.pos.y);
        let lhs = (x * x + y * y).powi(2);
        let rhs = a * a * (x * x - y * y);
        assert!((lhs - rhs).abs() < 1e-6 * a.powi(4), "t {t}");
        assert!((p.pos.z - a).abs() < 1e-9);
        let q = f.sample(t + period);
        assert!((p.pos - q.pos).norm() < 1e-9);
    }
}

/// The report's eq. 3.1-3.2 divide by (1 - e^{-t/tau}); near t = 0 that is 0/0
/// with limit (x, y) -> (A w tau / 2, -A w tau / 2) = (10 pi, -10 pi) m ~ (31.4, -31.4) m
/// for the default parameters, i.e. a 44 m jump away from the origin where z starts.
#[test]
fn report_division_form_jumps_at_start() {
    let (a, w, tau) = (20.0f64, 2.0 * PI / 20.0, 10.0);
    let report = |t: f64| {
        let s = w * t - PI / 2.0;
        let d = (1.0 + s.sin().powi(2)) * (1.0 - (-t / tau).exp());
        (a * s.cos() / d, a * s.sin() * s.cos() / d)
    };
    let (x, y) = report(1e-7);
    assert!((x - 10.0 * PI).abs() < 1e-4, "x(0+) = {x}");
    assert!((y + 10.0 * PI).abs() < 1e-4, "y(0+) = {y}");
    // the implemented (factor) form starts at the origin instead
    let p = Figure8::default().sample(1e-7);
    assert!(p.pos.norm() < 1e-6);
}

#[test]
fn hover_reference_is_constant() {
    let h = Hover::new(Vector3::new(1.0, -2.0, 3.0), 0.7).unwrap();
    for &t in &[0.0, 1.0, 1e3, -5.0] {
        let p = h.sample(t);
        assert_eq!(p.pos, Vector3::new(1.0, -2.0, 3.0));
        assert_eq!(p.vel, Vector3::zeros());
        assert_eq!(p.acc, Vector3::zeros());
        assert_eq!(p.yaw, 0.7);
    }
    let any = AnyReference::Hover(h);
    assert_eq!(any.sample(3.0), h.sample(3.0));
    let f = Figure8::default();
    assert_eq!(AnyReference::default().sample(12.3), f.sample(12.3));
}

#[test]
fn invalid_references_are_rejected() {
    assert!(matches!(
        Hover::new(Vector3::new(f64::NAN, 0.0, 0.0), 0.0),
        Err(DynError::NonFinite { name: "pos" })
    ));
    assert!(Hover::new(Vector3::zeros(), f64::INFINITY).is_err());
    assert!(Figure8::new(0.0, 1.0, 1.0).is_err());
    assert!(Figure8::new(-1.0, 1.0, 1.0).is_err());
    assert!(Figure8::new(1.0, f64::NAN, 1.0).is_err());
    assert!(Figure8::new(1.0, 1.0, 0.0).is_err());
    assert!(Figure8::new(1.0, 1.0, f64::INFINITY).is_err());
    assert!(Figure8::new(20.0, 0.3, 10.0).is_ok());
}
