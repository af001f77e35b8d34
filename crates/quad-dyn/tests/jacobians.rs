//! Analytic hover Jacobians and the control-affine split against finite
//! differences of `Quadrotor::derivative`.

use nalgebra::Vector3;
use proptest::prelude::*;
use quad_dyn::{
    jacobians_fd, linearize_hover, Input, MatA, MatB, Params, Quadrotor, State, NU, NX,
};

fn model() -> Quadrotor {
    Quadrotor::new(Params::default()).unwrap()
}

/// Central differences written here, independent of `jacobians_fd`.
fn fd(m: &Quadrotor, x: &State, u: &Input, f: &Vector3<f64>, h: f64) -> (MatA, MatB) {
    let mut a = MatA::zeros();
    for j in 0..NX {
        let mut e = State::zeros();
        e[j] = h;
        a.set_column(
            j,
            &((m.derivative(&(x + e), u, f) - m.derivative(&(x - e), u, f)) / (2.0 * h)),
        );
    }
    let mut b = MatB::zeros();
    for j in 0..NU {
        let mut e = Input::zeros();
        e[j] = h;
        b.set_column(
            j,
            &((m.derivative(x, &(u + e), f) - m.derivative(x, &(u - e), f)) / (2.0 * h)),
        );
    }
    (a, b)
}

fn hover_state(pos: Vector3<f64>, yaw: f64) -> State {
    let mut x = State::zeros();
    x.fixed_rows_mut::<3>(0).copy_from(&pos);
    x[8] = yaw;
    x
}

#[test]
fn hover_jacobians_match_finite_differences() {
    let m = model();
    let u = m.hover_input();
    for &yaw in &[0.0, 0.4, -1.2, 2.5, core::f64::consts::PI, -3.0] {
        let x = hover_state(Vector3::new(3.0, -1.0, 7.0), yaw);
        let (a, b) = linearize_hover(&m, yaw);
        let (a_fd, b_fd) = fd(&m, &x, &u, &Vector3::zeros(), 1e-5);
        let ea = (a - a_fd).abs().max();
        let eb = (b - b_fd).abs().max();
        assert!(ea < 1e-7, "yaw {yaw}: A error {ea:e}");
        assert!(eb < 1e-7, "yaw {yaw}: B error {eb:e}");
        // and the library's own finite differences agree with the analytic ones
        let (a_lib, b_lib) = jacobians_fd(&m, &x, &u, &Vector3::zeros(), 1e-6);
        assert!((a - a_lib).abs().max() < 1e-6);
        assert!((b - b_lib).abs().max() < 1e-6);
        // the hover point is an equilibrium of the linearized model too
        assert!(m.derivative(&x, &u, &Vector3::zeros()).norm() < 1e-12);
    }
}

#[test]
fn hover_jacobian_structure() {
    // Gravity couples roll and pitch into horizontal acceleration with magnitude g.
    let m = model();
    let g = m.params().g;
    let (a, _) = linearize_hover(&m, 0.0);
    // yaw 0: +pitch accelerates towards +x, +roll towards -y (z up, R = Rz Ry Rx)
    assert!((a[(3, 7)] - g).abs() < 1e-12);
    assert!((a[(4, 6)] + g).abs() < 1e-12);
}

fn state_strategy() -> impl Strategy<Value = State> {
    (
        prop::array::uniform6(-10.0..10.0f64),
        -3.0..3.0f64,
        -1.3..1.3f64,
        -3.0..3.0f64,
        prop::array::uniform3(-5.0..5.0f64),
    )
        .prop_map(|(pv, phi, theta, psi, rates)| {
            let mut x = State::zeros();
            x.as_mut_slice()[..6].copy_from_slice(&pv);
            x[6] = phi;
            x[7] = theta;
            x[8] = psi;
            x.as_mut_slice()[9..].copy_from_slice(&rates);
            x
        })
}

fn input_strategy() -> impl Strategy<Value = Input> {
    prop::array::uniform4(0.0..4.0f64).prop_map(|a| Input::from_column_slice(&a))
}

fn force_strategy() -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-5.0..5.0f64).prop_map(|a| Vector3::from_column_slice(&a))
}

proptest! {
    /// `f(x) + g(x) u == derivative(x, u)` (eq. 2.31's control-affine form).
    #[test]
    fn control_affine_split_is_consistent(x in state_strategy(), u in input_strategy(), f in force_strategy()) {
        let m = model();
        let full = m.derivative(&x, &u, &f);
        let split = m.drift(&x, &f) + m.input_matrix(&x) * u;
        let scale = full.norm().max(1.0);
        prop_assert!((full - split).norm() < 1e-11 * scale, "{:e}", (full - split).norm());
    }

    /// `g(x)` is the derivative of the dynamics in the rotor thrusts.
    #[test]
    fn input_matrix_matches_finite_differences(x in state_strategy(), u in input_strategy(), f in force_strategy()) {
        let m = model();
        let g = m.input_matrix(&x);
        let (_, b_fd) = fd(&m, &x, &u, &f, 1e-3);
        let scale = g.abs().max().max(1.0);
        prop_assert!((g - b_fd).abs().max() < 1e-8 * scale, "{:e}", (g - b_fd).abs().max());
    }

    /// `f(x)` does not depend on the input, and `derivative(x, 0) == f(x)`.
    #[test]
    fn drift_is_zero_input_dynamics(x in state_strategy(), f in force_strategy()) {
        let m = model();
        let d0 = m.derivative(&x, &Input::zeros(), &f);
        prop_assert!((d0 - m.drift(&x, &f)).norm() < 1e-11 * d0.norm().max(1.0));
    }
}
