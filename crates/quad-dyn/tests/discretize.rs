//! Matrix exponential against closed forms and zero-order-hold discretization
//! against a fine RK4 integration of the continuous linear system.

use nalgebra::{Matrix2, Matrix3, Matrix4, Rotation3, SMatrix, Unit, Vector2, Vector3};
use quad_dyn::{
    discrete_hover_model, discretize, expm, linearize_hover, rk4_generic, DynError, MatA, MatB,
    Params, Quadrotor, State, NU, NX,
};

#[test]
fn expm_of_plane_rotation_generator() {
    for &th in &[0.0, 0.1, 1.0, -2.5, 10.0, 100.0] {
        let e = expm(&Matrix2::new(0.0, -th, th, 0.0));
        let (s, c) = f64::sin_cos(th);
        let r = Matrix2::new(c, -s, s, c);
        // scaling and squaring loses ~ log2(|th|) bits
        assert!(
            (e - r).abs().max() < 1e-13 * th.abs().max(1.0),
            "theta {th}"
        );
    }
}

#[test]
fn expm_of_skew_matrix_is_rodrigues() {
    let axis = Unit::new_normalize(Vector3::new(1.0, -2.0, 0.5));
    for &angle in &[0.3, 2.0, -4.0] {
        let k = axis.into_inner() * angle;
        let skew = Matrix3::new(0.0, -k.z, k.y, k.z, 0.0, -k.x, -k.y, k.x, 0.0);
        let r = Rotation3::from_axis_angle(&axis, angle).into_inner();
        assert!((expm(&skew) - r).abs().max() < 1e-14);
    }
}

#[test]
fn expm_of_nilpotent_is_a_finite_series() {
    let n = Matrix4::new(
        0.0, 2.0, -1.0, 3.0, //
        0.0, 0.0, 4.0, 0.5, //
        0.0, 0.0, 0.0, -6.0, //
        0.0, 0.0, 0.0, 0.0,
    );
    let n2 = n * n;
    let exact = Matrix4::identity() + n + n2 / 2.0 + n2 * n / 6.0;
    assert!((expm(&n) - exact).abs().max() < 1e-12 * exact.abs().max());
}

#[test]
fn expm_of_diagonal_and_inverse() {
    let d = Matrix3::from_diagonal(&Vector3::new(-3.0, 0.5, 2.0));
    let e = expm(&d);
    let exact = Matrix3::from_diagonal(&Vector3::new((-3.0f64).exp(), 0.5f64.exp(), 2.0f64.exp()));
    assert!((e - exact).abs().max() < 1e-14 * exact.abs().max());
    let m = Matrix3::new(0.2, -1.0, 0.3, 0.5, -0.1, 2.0, -0.7, 0.4, 0.0);
    assert!((expm(&m) * expm(&-m) - Matrix3::identity()).abs().max() < 1e-13);
}

#[test]
fn zoh_of_double_integrator_closed_form() {
    let dt = 0.02;
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let b = Vector2::new(0.0, 1.0);
    let (ad, bd) = discretize(&a, &b, dt).unwrap();
    assert!((ad - Matrix2::new(1.0, dt, 0.0, 1.0)).abs().max() < 1e-16);
    assert!((bd - Vector2::new(dt * dt / 2.0, dt)).abs().max() < 1e-17);
}

/// Ad e_i is the state after dt from x = e_i with u = 0; Bd e_j from x = 0 with
/// u = e_j held constant, each integrated by RK4 with 2000 substeps.
#[test]
fn zoh_of_hover_model_matches_fine_integration() {
    let model = Quadrotor::new(Params::default()).unwrap();
    for &(yaw, dt) in &[(0.0, 0.02), (0.9, 0.02), (-2.0, 0.1)] {
        let (a, b) = linearize_hover(&model, yaw);
        let (ad, bd) = discretize(&a, &b, dt).unwrap();
        let (ad2, bd2) = discrete_hover_model(&model, yaw, dt).unwrap();
        assert_eq!((ad, bd), (ad2, bd2));
        let n = 2000;
        let h = dt / n as f64;
        let run = |x0: State, u: SMatrix<f64, NU, 1>| {
            let mut x = x0;
            for _ in 0..n {
                x = rk4_generic(|s| a * s + b * u, &x, h);
            }
            x
        };
        let mut ad_rk = MatA::zeros();
        for i in 0..NX {
            let mut e = State::zeros();
            e[i] = 1.0;
            ad_rk.set_column(i, &run(e, SMatrix::zeros()));
        }
        let mut bd_rk = MatB::zeros();
        for j in 0..NU {
            let mut e = SMatrix::<f64, NU, 1>::zeros();
            e[j] = 1.0;
            bd_rk.set_column(j, &run(State::zeros(), e));
        }
        let ea = (ad - ad_rk).abs().max();
        let eb = (bd - bd_rk).abs().max() / bd.abs().max();
        assert!(ea < 1e-12, "yaw {yaw} dt {dt}: Ad error {ea:e}");
        assert!(eb < 1e-12, "yaw {yaw} dt {dt}: Bd error {eb:e}");
    }
}

#[test]
fn discretize_rejects_bad_arguments() {
    let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
    let b = Vector2::new(0.0, 1.0);
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            discretize(&a, &b, dt),
            Err(DynError::InvalidArgument { name: "dt", .. })
        ));
    }
    let bad = Matrix2::new(0.0, f64::NAN, 0.0, 0.0);
    assert!(matches!(
        discretize(&bad, &b, 0.01),
        Err(DynError::NonFinite { name: "A" })
    ));
    assert!(matches!(
        discretize(&a, &Vector2::new(f64::INFINITY, 0.0), 0.01),
        Err(DynError::NonFinite { name: "B" })
    ));
}
