//! The Euler–Lagrange model (Euler angles and Euler rates) against an
//! independent Newton–Euler rigid-body model (rotation matrix and body rates).
//!
//! Nothing here uses the crate's `rotation`, `euler_rate_matrix` or `Mixer`:
//! the rotation is built from nalgebra's elementary rotations, body rates from
//! the kinematic chain, and the body wrench from the rotor positions (`r x F`)
//! and the rotors' reaction torques.

use nalgebra::{Matrix3, Rotation3, SVector, Vector3};
use quad_dyn::{rk4_generic, rk4_step, Input, Params, Quadrotor, State, StateExt};

/// Newton–Euler state: position (3), velocity (3), rotation matrix (9, column-major), body rates (3).
type NeState = SVector<f64, 18>;

/// Body-to-inertial rotation `Rz(psi) Ry(theta) Rx(phi)` from nalgebra's axis rotations.
fn rot_zyx(eta: &Vector3<f64>) -> Matrix3<f64> {
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), eta[2]);
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), eta[1]);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), eta[0]);
    (rz * ry * rx).into_inner()
}

/// Body rates from Euler rates through the kinematic chain of `R = Rz Ry Rx`:
/// `omega = phidot e1 + Rx^T thetadot e2 + Rx^T Ry^T psidot e3`.
fn body_rates(eta: &Vector3<f64>, etadot: &Vector3<f64>) -> Vector3<f64> {
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), eta[1]);
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), eta[0]);
    Vector3::x() * etadot[0]
        + rx.inverse() * (Vector3::y() * etadot[1])
        + rx.inverse() * (ry.inverse() * (Vector3::z() * etadot[2]))
}

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0)
}

/// Body wrench `(T, M_B)` from the rotor layout: rotors at `(+l,0)`, `(0,-l)`,
/// `(-l,0)`, `(0,+l)`, spinning CCW, CW, CCW, CW seen from above. Each rotor
/// pushes `f_i e3` at `r_i` and its drag torque on the body is opposite to
/// its spin: `-s_i (Km/Kf) f_i e3` with `s_i = +1` for CCW.
fn wrench_geometric(p: &Params, u: &Input) -> (f64, Vector3<f64>) {
    let l = p.arm;
    let pos = [
        Vector3::new(l, 0.0, 0.0),
        Vector3::new(0.0, -l, 0.0),
        Vector3::new(-l, 0.0, 0.0),
        Vector3::new(0.0, l, 0.0),
    ];
    let spin_ccw = [1.0, -1.0, 1.0, -1.0];
    let mut t = 0.0;
    let mut m = Vector3::zeros();
    for i in 0..4 {
        let f = Vector3::new(0.0, 0.0, u[i]);
        t += u[i];
        m += pos[i].cross(&f);
        m -= Vector3::z() * (spin_ccw[i] * p.km / p.kf * u[i]);
    }
    (t, m)
}

fn ne_derivative(p: &Params, x: &NeState, u: &Input, f_ext: &Vector3<f64>) -> NeState {
    let v = x.fixed_rows::<3>(3).into_owned();
    let r = Matrix3::from_column_slice(&x.as_slice()[6..15]);
    let w = x.fixed_rows::<3>(15).into_owned();
    let inertia = Matrix3::from_diagonal(&Vector3::new(p.ix, p.iy, p.iz));
    let (t, m) = wrench_geometric(p, u);
    let acc =
        (r * Vector3::new(0.0, 0.0, t) - v * p.drag + f_ext) / p.mass - Vector3::new(0.0, 0.0, p.g);
    let rdot = r * skew(&w);
    let wdot =
        inertia.try_inverse().expect("diagonal positive inertia") * (m - w.cross(&(inertia * w)));
    let mut dx = NeState::zeros();
    dx.fixed_rows_mut::<3>(0).copy_from(&v);
    dx.fixed_rows_mut::<3>(3).copy_from(&acc);
    dx.as_mut_slice()[6..15].copy_from_slice(rdot.as_slice());
    dx.fixed_rows_mut::<3>(15).copy_from(&wdot);
    dx
}

fn ne_from_model_state(x: &State) -> NeState {
    let eta = x.euler();
    let mut ne = NeState::zeros();
    ne.fixed_rows_mut::<3>(0).copy_from(&x.position());
    ne.fixed_rows_mut::<3>(3).copy_from(&x.velocity());
    ne.as_mut_slice()[6..15].copy_from_slice(rot_zyx(&eta).as_slice());
    ne.fixed_rows_mut::<3>(15)
        .copy_from(&body_rates(&eta, &x.euler_rates()));
    ne
}

/// Aggressive but gimbal-lock-free input: large differential thrust, all rotors
/// varying at different rates (N).
fn input_at(p: &Params, t: f64) -> Input {
    let h = p.hover_thrust();
    Input::new(
        h * (1.2 + 0.15 * (7.0 * t).sin()),
        h * (1.0 + 0.12 * (5.0 * t + 1.0).sin()),
        h * (1.1 + 0.15 * (6.0 * t + 2.0).cos()),
        h * (1.0 + 0.12 * (4.0 * t + 0.5).sin()),
    )
}

#[test]
fn trajectories_agree_with_newton_euler() {
    let p = Params::default();
    let model = Quadrotor::new(p).unwrap();
    let mut x = State::from_blocks(
        &Vector3::new(0.3, -0.2, 1.0),
        &Vector3::new(1.0, 0.5, -0.4),
        &Vector3::new(0.3, -0.25, 0.8),
        &Vector3::new(1.0, -1.2, 2.0),
    );
    let mut ne = ne_from_model_state(&x);
    let dt = 1e-4;
    let steps = 15_000; // 1.5 s
    let f_ext = |t: f64| Vector3::new(2.0 * (0.9 * t).sin(), -1.0, 0.5 * t);
    let mut max_theta: f64 = 0.0;
    let mut max_rate: f64 = 0.0;
    let mut max_err = [0.0f64; 4];
    for k in 0..steps {
        let t = k as f64 * dt;
        let u = input_at(&p, t);
        let f = f_ext(t);
        x = rk4_step(&model, &x, &u, &f, dt);
        ne = rk4_generic(|s| ne_derivative(&p, s, &u, &f), &ne, dt);

        let eta = x.euler();
        max_theta = max_theta.max(eta[1].abs());
        let r_ne = Matrix3::from_column_slice(&ne.as_slice()[6..15]);
        let w_ne = ne.fixed_rows::<3>(15).into_owned();
        max_rate = max_rate.max(w_ne.norm());
        let errs = [
            (rot_zyx(&eta) - r_ne).norm(),
            (body_rates(&eta, &x.euler_rates()) - w_ne).norm() / w_ne.norm().max(1.0),
            (x.position() - ne.fixed_rows::<3>(0)).norm(),
            (x.velocity() - ne.fixed_rows::<3>(3)).norm(),
        ];
        for (m, e) in max_err.iter_mut().zip(errs) {
            *m = m.max(e);
        }
    }
    // the motion really is aggressive and stays away from gimbal lock
    assert!(max_rate > 5.0, "max body rate {max_rate} rad/s");
    assert!(max_theta < 1.3, "theta reached {max_theta} rad");
    let names = ["rotation", "body rate (rel.)", "position", "velocity"];
    for (n, e) in names.iter().zip(max_err) {
        assert!(e < 1e-9, "{n}: max error {e:e}");
    }
}

/// Angular acceleration of the Lagrangian model mapped to the body frame,
/// `omega' = W eta'' + W' eta'`, equals Newton–Euler's `I^-1 (M - omega x I omega)`.
#[test]
fn pointwise_accelerations_agree() {
    use rand::{Rng, SeedableRng};
    let p = Params::default();
    let model = Quadrotor::new(p).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let h = p.hover_thrust();
    for _ in 0..2000 {
        let eta = Vector3::new(
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.3..1.3),
            rng.random_range(-3.0..3.0),
        );
        let etadot = Vector3::from_fn(|_, _| rng.random_range(-6.0..6.0));
        let vel = Vector3::from_fn(|_, _| rng.random_range(-10.0..10.0));
        let u = Input::from_fn(|_, _| rng.random_range(0.0..3.0 * h));
        let f = Vector3::from_fn(|_, _| rng.random_range(-5.0..5.0));
        let x = State::from_blocks(&Vector3::zeros(), &vel, &eta, &etadot);
        let dx = model.derivative(&x, &u, &f);
        let etadd = dx.fixed_rows::<3>(9).into_owned();

        // W and W' for R = Rz Ry Rx, derived here by hand from body_rates().
        let (sf, cf) = eta[0].sin_cos();
        let (st, ct) = eta[1].sin_cos();
        let (fd, td) = (etadot[0], etadot[1]);
        let w = Matrix3::new(1.0, 0.0, -st, 0.0, cf, ct * sf, 0.0, -sf, cf * ct);
        let wdot = Matrix3::new(
            0.0,
            0.0,
            -ct * td,
            0.0,
            -sf * fd,
            -st * sf * td + ct * cf * fd,
            0.0,
            -cf * fd,
            -sf * ct * fd - cf * st * td,
        );
        let omega = body_rates(&eta, &etadot);
        assert!((w * etadot - omega).norm() < 1e-12);
        let omegadot_model = w * etadd + wdot * etadot;

        let ne = ne_derivative(&p, &ne_from_model_state(&x), &u, &f);
        let omegadot_ne = ne.fixed_rows::<3>(15).into_owned();
        let scale = omegadot_ne.norm().max(1.0);
        assert!(
            (omegadot_model - omegadot_ne).norm() < 1e-9 * scale,
            "eta {eta:?} etadot {etadot:?}: {omegadot_model:?} vs {omegadot_ne:?}"
        );
        // translational acceleration
        let acc_ne = ne.fixed_rows::<3>(3).into_owned();
        assert!((dx.fixed_rows::<3>(3) - acc_ne).norm() < 1e-12 * acc_ne.norm().max(1.0));
    }
}
