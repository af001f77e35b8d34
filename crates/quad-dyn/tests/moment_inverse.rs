//! `Quadrotor::moment_for_euler_accel` inverts the model's rotational dynamics: the
//! moment it returns, fed to the forward model (`derivative`), gives back the asked
//! Euler acceleration at random attitudes and rates, and at hover it is `I etadd`.

use proptest::prelude::*;
use quad_dyn::prelude::*;

proptest! {
    #[test]
    fn forward_model_gives_back_the_euler_acceleration(
        phi in -1.2f64..1.2, theta in -1.2f64..1.2, psi in -3.0f64..3.0,
        p in -5.0f64..5.0, q in -5.0f64..5.0, r in -5.0f64..5.0,
        a in -50.0f64..50.0, b in -50.0f64..50.0, c in -20.0f64..20.0,
    ) {
        let m = Quadrotor::new(Params::default()).unwrap();
        let eta = Vector3::new(phi, theta, psi);
        let rates = Vector3::new(p, q, r);
        let etadd = Vector3::new(a, b, c);
        let mb = m.moment_for_euler_accel(&eta, &rates, &etadd);
        let thrust = 5.0;
        let u = m.mixer().thrusts(&Vector4::new(thrust, mb[0], mb[1], mb[2]));
        let x = State::from_blocks(&Vector3::zeros(), &Vector3::zeros(), &eta, &rates);
        let dx = m.derivative(&x, &u, &Vector3::zeros());
        let got = dx.fixed_rows::<3>(9).into_owned();
        prop_assert!((got - etadd).norm() <= 1e-9 * (1.0 + etadd.norm()), "{got} vs {etadd}");
    }
}

#[test]
fn at_hover_it_is_the_inertia_times_the_acceleration() {
    let m = Quadrotor::new(Params::default()).unwrap();
    let etadd = Vector3::new(3.0, -2.0, 1.0);
    let mb = m.moment_for_euler_accel(&Vector3::zeros(), &Vector3::zeros(), &etadd);
    assert!((mb - m.inertia() * etadd).norm() < 1e-15);
}
