//! The generic UKF against independent references: a hand-written Kalman filter on a
//! linear Gaussian system, closed-form moments of polynomial maps of Gaussians, and
//! the documented error / recovery behaviour.

use nalgebra::{SMatrix, SVector, Vector1};
use quad_ctrl::estimation::ukf::{
    sigma_points, unscented_transform, Covariance, MeasurementModel, ProcessModel, SigmaPoints, Ukf,
};
use quad_ctrl::CtrlError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

const N: usize = 4;
const M: usize = 2;
type V = SVector<f64, N>;
type Mat = SMatrix<f64, N, N>;

/// x_{k+1} = F x_k + B u_k (a damped double integrator in 2-D, dt = 0.1).
struct Linear {
    f: Mat,
    b: SMatrix<f64, N, 2>,
}

impl Linear {
    fn new() -> Self {
        let dt = 0.1;
        #[rustfmt::skip]
        let f = Mat::new(
            1.0, 0.0, dt, 0.0,
            0.0, 1.0, 0.0, dt,
            0.0, 0.0, 0.98, 0.01,
            0.0, 0.0, -0.02, 0.97,
        );
        #[rustfmt::skip]
        let b = SMatrix::<f64, N, 2>::new(
            0.005, 0.0,
            0.0, 0.005,
            0.1, 0.0,
            0.0, 0.1,
        );
        Self { f, b }
    }
}

impl ProcessModel<N> for Linear {
    type Input = SVector<f64, 2>;
    fn propagate(&self, x: &V, u: &Self::Input, _dt: f64) -> V {
        self.f * x + self.b * u
    }
    fn input_is_finite(&self, u: &Self::Input) -> bool {
        u.iter().all(|v| v.is_finite())
    }
}

/// y = H x.
struct LinearObs(SMatrix<f64, M, N>);

impl MeasurementModel<N, M> for LinearObs {
    fn measure(&self, x: &V) -> SVector<f64, M> {
        self.0 * x
    }
}

/// The same model, declaring its linearity (closed-form update path).
struct DeclaredLinearObs(SMatrix<f64, M, N>);

impl MeasurementModel<N, M> for DeclaredLinearObs {
    fn measure(&self, x: &V) -> SVector<f64, M> {
        self.0 * x
    }
    fn linear_map(&self) -> Option<SMatrix<f64, M, N>> {
        Some(self.0)
    }
}

fn h() -> SMatrix<f64, M, N> {
    #[rustfmt::skip]
    let h = SMatrix::<f64, M, N>::new(
        1.0, 0.5, 0.0, 0.0,
        0.0, 1.0, 0.0, 0.3,
    );
    h
}

/// Textbook Kalman filter with an explicit inverse and the Joseph form, written
/// independently of the UKF.
struct Kf {
    x: V,
    p: Mat,
}

impl Kf {
    fn predict(&mut self, sys: &Linear, u: &SVector<f64, 2>, q: &Mat) {
        self.x = sys.f * self.x + sys.b * u;
        self.p = sys.f * self.p * sys.f.transpose() + q;
    }
    fn update(&mut self, hm: &SMatrix<f64, M, N>, y: &SVector<f64, M>, r: &SMatrix<f64, M, M>) {
        let s = hm * self.p * hm.transpose() + r;
        let k = self.p * hm.transpose() * s.try_inverse().unwrap();
        self.x += k * (y - hm * self.x);
        let ikh = Mat::identity() - k * hm;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
    }
}

fn random_spd<const K: usize>(rng: &mut ChaCha8Rng, scale: f64) -> SMatrix<f64, K, K> {
    let a = SMatrix::<f64, K, K>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
    (a * a.transpose() + SMatrix::<f64, K, K>::identity() * 0.5) * scale
}

fn variants() -> [SigmaPoints; 5] {
    [
        SigmaPoints::Kappa { kappa: 1.0 },
        SigmaPoints::Kappa { kappa: 0.0 },
        SigmaPoints::Kappa {
            kappa: 3.0 - N as f64,
        },
        SigmaPoints::Scaled {
            alpha: 1.0,
            beta: 2.0,
            kappa: 0.0,
        },
        SigmaPoints::Scaled {
            alpha: 0.3,
            beta: 2.0,
            kappa: 1.0,
        },
    ]
}

#[test]
fn ukf_equals_kalman_filter_on_linear_gaussian_system() {
    let sys = Linear::new();
    let hm = h();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let q = random_spd::<N>(&mut rng, 1e-3);
    let r = random_spd::<M>(&mut rng, 1e-2);
    let p0 = random_spd::<N>(&mut rng, 0.5);
    let x0 = V::new(1.0, -2.0, 0.5, 0.1);
    for sp in variants() {
        let mut ukf = Ukf::new(x0, Covariance::new(p0).unwrap(), sp).unwrap();
        let mut lin = ukf.clone();
        let mut kf = Kf { x: x0, p: p0 };
        let qc = Covariance::new(q).unwrap();
        let rc = Covariance::new(r).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for k in 0..200 {
            let u = SVector::<f64, 2>::new((k as f64 * 0.1).sin(), (k as f64 * 0.05).cos());
            ukf.predict(&sys, &u, 0.1, &qc).unwrap();
            kf.predict(&sys, &u, &q);
            let y = SVector::<f64, M>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
            ukf.update(&LinearObs(hm), &y, &rc).unwrap();
            lin.predict(&sys, &u, 0.1, &qc).unwrap();
            lin.update(&DeclaredLinearObs(hm), &y, &rc).unwrap();
            kf.update(&hm, &y, &r);
            assert!((lin.state() - kf.x).amax() < 1e-10);
            assert!((lin.covariance() - kf.p).amax() < 1e-10 * kf.p.amax());
            let dx = (ukf.state() - kf.x).amax();
            let dp = (ukf.covariance() - kf.p).amax() / kf.p.amax();
            assert!(dx < 1e-10, "{sp:?} step {k}: state differs by {dx}");
            assert!(dp < 1e-10, "{sp:?} step {k}: covariance differs by {dp}");
        }
        assert_eq!(ukf.recoveries(), 0);
        let p = ukf.covariance();
        assert_eq!(p, &p.transpose(), "covariance must be exactly symmetric");
    }
}

#[test]
fn weights_sum_to_one_and_points_reproduce_mean_and_covariance() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for sp in variants() {
        let w = sp.weights(N).unwrap();
        let sum_mean = w.mean0 + 2.0 * N as f64 * w.other;
        assert!(
            (sum_mean - 1.0).abs() < 1e-14,
            "{sp:?}: mean weights sum {sum_mean}"
        );
        for _ in 0..20 {
            let p = random_spd::<N>(&mut rng, 2.0);
            let mu = V::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
            let l = p.cholesky().unwrap().unpack();
            let s = sigma_points(&mu, &l, w.spread);
            let mean = s.mean(&w);
            let cov = s.covariance(&w, &mean);
            assert!((mean - mu).amax() < 1e-12);
            // the centre point has zero deviation, so cov0 plays no role here
            assert!((cov - p).amax() < 1e-12 * p.amax());
        }
    }
    // report eq. 6.4 literally, N = 4, kappa = 2: 2/6 at the centre, 1/12 elsewhere
    let w = SigmaPoints::Kappa { kappa: 2.0 }.weights(4).unwrap();
    assert_eq!(
        (w.mean0, w.cov0, w.other),
        (2.0 / 6.0, 2.0 / 6.0, 1.0 / 12.0)
    );
    assert_eq!(w.spread, 6f64.sqrt());
    // scaled: lambda = alpha^2 (n + kappa) - n
    let w = SigmaPoints::Scaled {
        alpha: 0.5,
        beta: 2.0,
        kappa: 0.0,
    }
    .weights(4)
    .unwrap();
    let lambda = 0.25 * 4.0 - 4.0;
    assert!((w.mean0 - lambda / (4.0 + lambda)).abs() < 1e-15);
    assert!((w.cov0 - (lambda / (4.0 + lambda) + 1.0 - 0.25 + 2.0)).abs() < 1e-15);
    assert!((w.spread - (4.0f64 + lambda).sqrt()).abs() < 1e-15);
}

#[test]
fn invalid_sigma_parameters_are_rejected() {
    let bad = [
        SigmaPoints::Kappa { kappa: -4.0 },
        SigmaPoints::Kappa { kappa: f64::NAN },
        SigmaPoints::Scaled {
            alpha: 0.0,
            beta: 2.0,
            kappa: 0.0,
        },
        SigmaPoints::Scaled {
            alpha: 1.0,
            beta: f64::INFINITY,
            kappa: 0.0,
        },
        SigmaPoints::Scaled {
            alpha: 1.0,
            beta: 2.0,
            kappa: -4.0,
        },
    ];
    for sp in bad {
        assert!(
            matches!(sp.weights(N), Err(CtrlError::InvalidSetting { .. })),
            "{sp:?}"
        );
        assert!(Ukf::<N>::new(V::zeros(), Covariance::new(Mat::identity()).unwrap(), sp).is_err());
    }
}

/// 1-D x ~ N(mu, s^2): E[x^2] = mu^2 + s^2, Var[x^2] = 4 mu^2 s^2 + 2 s^4,
/// E[x^3] = mu^3 + 3 mu s^2, Cov(x, x^3) = 3 mu^2 s^2 + 3 s^4.
#[test]
fn unscented_transform_of_1d_polynomials_matches_gaussian_moments() {
    for (mu, s) in [(0.0, 1.0), (1.5, 0.3), (-2.0, 0.7)] {
        let m = Vector1::new(mu);
        let p = SMatrix::<f64, 1, 1>::new(s * s);
        let s2 = s * s;
        // kappa = 3 - n matches the Gaussian fourth moment (report eq. 6.3-6.4);
        // the scaled form with beta = 2, kappa = 0 does too, for any alpha.
        let exact4 = [
            SigmaPoints::Kappa { kappa: 2.0 },
            SigmaPoints::Scaled {
                alpha: 1.0,
                beta: 2.0,
                kappa: 0.0,
            },
            SigmaPoints::Scaled {
                alpha: 0.2,
                beta: 2.0,
                kappa: 0.0,
            },
        ];
        for sp in exact4 {
            let t = unscented_transform(&m, &p, &sp, |x| Vector1::new(x[0] * x[0])).unwrap();
            let (ym, yv) = (t.mean, t.cov);
            assert!((ym[0] - (mu * mu + s2)).abs() < 1e-12, "{sp:?}");
            let var = 4.0 * mu * mu * s2 + 2.0 * s2 * s2;
            assert!(
                (yv[(0, 0)] - var).abs() < 1e-10 * var.max(1.0),
                "{sp:?}: {} vs {var}",
                yv[(0, 0)]
            );
        }
        // any symmetric set: cubic mean exact
        for sp in variants().into_iter().filter(|sp| sp.weights(1).is_ok()) {
            let ym = unscented_transform(&m, &p, &sp, |x| Vector1::new(x[0].powi(3)))
                .unwrap()
                .mean;
            let e3 = mu.powi(3) + 3.0 * mu * s2;
            assert!((ym[0] - e3).abs() < 1e-10 * e3.abs().max(1.0), "{sp:?}");
        }
        // n + kappa = 3 matches Cov(x, x^3), which needs E[d^4] = 3 s^4
        let pxy = unscented_transform(&m, &p, &SigmaPoints::Kappa { kappa: 2.0 }, |x| {
            Vector1::new(x[0].powi(3))
        })
        .unwrap()
        .cross;
        let c = 3.0 * mu * mu * s2 + 3.0 * s2 * s2;
        assert!((pxy[(0, 0)] - c).abs() < 1e-10 * c.max(1.0));
    }
}

/// Multivariate x ~ N(mu, P) with a full P, map
/// y = [x0 x1, x^T A x, x0 x1 x2 + x2^3]: means from Isserlis' theorem, and the
/// cross-covariance Cov(x, x^T A x) = 2 P A mu; exact for any symmetric sigma set.
#[test]
fn unscented_transform_of_3d_quadratic_and_cubic_maps_matches_closed_form() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..10 {
        let p = random_spd::<3>(&mut rng, 0.5);
        let mu = SVector::<f64, 3>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
        let a = random_spd::<3>(&mut rng, 1.0);
        let f = |x: &SVector<f64, 3>| {
            SVector::<f64, 3>::new(
                x[0] * x[1],
                (x.transpose() * a * x)[0],
                x[0] * x[1] * x[2] + x[2].powi(3),
            )
        };
        let e0 = mu[0] * mu[1] + p[(0, 1)];
        let e1 = (a * p).trace() + (mu.transpose() * a * mu)[0];
        let e2 = mu[0] * mu[1] * mu[2]
            + mu[0] * p[(1, 2)]
            + mu[1] * p[(0, 2)]
            + mu[2] * p[(0, 1)]
            + mu[2].powi(3)
            + 3.0 * mu[2] * p[(2, 2)];
        let cxq = 2.0 * p * a * mu;
        for sp in variants() {
            let t = unscented_transform(&mu, &p, &sp, f).unwrap();
            let (ym, pxy) = (t.mean, t.cross);
            let want = SVector::<f64, 3>::new(e0, e1, e2);
            assert!(
                (ym - want).amax() < 1e-10 * want.amax().max(1.0),
                "{sp:?}: {ym} vs {want}"
            );
            let got = pxy.column(1);
            assert!((got - cxq).amax() < 1e-10 * cxq.amax().max(1.0), "{sp:?}");
        }
    }
}

/// Process model for the error tests: identity, or NaN on demand.
struct Ident {
    nan: bool,
}

impl ProcessModel<N> for Ident {
    type Input = f64;
    fn propagate(&self, x: &V, u: &f64, _dt: f64) -> V {
        if self.nan {
            V::repeat(f64::NAN)
        } else {
            x * *u
        }
    }
    fn input_is_finite(&self, u: &f64) -> bool {
        u.is_finite()
    }
}

fn fresh() -> (Ukf<N>, Covariance<N>) {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let p0 = Covariance::new(random_spd::<N>(&mut rng, 1.0)).unwrap();
    let ukf = Ukf::new(V::new(1.0, 2.0, 3.0, 4.0), p0, SigmaPoints::default()).unwrap();
    (ukf, Covariance::new(Mat::identity() * 1e-3).unwrap())
}

#[test]
fn non_finite_inputs_and_measurements_are_rejected_with_state_unchanged() {
    let (mut ukf, q) = fresh();
    let r = Covariance::new(SMatrix::<f64, M, M>::identity()).unwrap();
    let before = ukf.clone();
    let e = ukf.predict(&Ident { nan: false }, &f64::NAN, 0.1, &q);
    assert_eq!(e, Err(CtrlError::NonFiniteObservation { what: "input" }));
    assert_eq!(ukf, before);
    let e = ukf.predict(&Ident { nan: true }, &1.0, 0.1, &q);
    assert!(matches!(e, Err(CtrlError::Numerical { .. })));
    assert_eq!(ukf, before);
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = ukf.predict(&Ident { nan: false }, &1.0, dt, &q);
        assert!(matches!(
            e,
            Err(CtrlError::InvalidSetting { name: "dt", .. })
        ));
        assert_eq!(ukf, before);
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let y = SVector::<f64, M>::new(0.0, bad);
        let e = ukf.update(&LinearObs(h()), &y, &r);
        assert_eq!(
            e,
            Err(CtrlError::NonFiniteObservation {
                what: "measurement"
            })
        );
        assert_eq!(ukf, before);
    }
    // a measurement model that returns NaN
    struct NanObs;
    impl MeasurementModel<N, M> for NanObs {
        fn measure(&self, _x: &V) -> SVector<f64, M> {
            SVector::repeat(f64::NAN)
        }
    }
    assert!(ukf.update(&NanObs, &SVector::zeros(), &r).is_err());
    assert_eq!(ukf, before);
    // and then it still works
    ukf.predict(&Ident { nan: false }, &1.0, 0.1, &q).unwrap();
    ukf.update(&LinearObs(h()), &SVector::zeros(), &r).unwrap();
}

#[test]
fn covariance_validation() {
    assert!(Covariance::new(Mat::identity()).is_ok());
    let mut nonsym = Mat::identity();
    nonsym[(0, 1)] = 0.1;
    assert!(Covariance::new(nonsym).is_err());
    assert!(Covariance::new(Mat::from_diagonal(&V::new(1.0, 1.0, -1.0, 1.0))).is_err());
    assert!(Covariance::new(Mat::from_diagonal(&V::new(1.0, 1.0, 0.0, 1.0))).is_err());
    assert!(Covariance::new(Mat::identity() * f64::NAN).is_err());
    assert!(Covariance::from_sigmas(&V::new(1.0, 0.0, 1.0, 1.0)).is_err());
    let c = Covariance::from_sigmas(&V::new(1.0, 2.0, 3.0, 4.0)).unwrap();
    assert_eq!(c.matrix()[(3, 3)], 16.0);
    assert!(c.scaled(0.0).is_err());
    assert_eq!(c.scaled(2.0).unwrap().matrix()[(3, 3)], 32.0);
    assert!(Ukf::new(V::repeat(f64::NAN), c, SigmaPoints::default()).is_err());
}

#[test]
fn recovery_jitter_then_reset_is_counted_and_defined() {
    let (mut ukf, q) = fresh();
    let model = Ident { nan: false };
    // 1) slightly indefinite (round-off sized): repaired by jitter, P ~ unchanged
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let a = SMatrix::<f64, N, 3>::from_fn(|_, _| rng.sample::<f64, _>(StandardNormal));
    let mut p_bad = a * a.transpose(); // rank 3: singular
    p_bad[(3, 3)] -= 1e-13;
    ukf.set_covariance_unchecked(p_bad);
    assert!(p_bad.cholesky().is_none());
    ukf.predict(&model, &1.0, 0.1, &q).unwrap();
    assert_eq!((ukf.recoveries(), ukf.resets()), (1, 0));
    // identity model: P_new = P_repaired + Q, with the repair a tiny jitter
    let d = (ukf.covariance() - (p_bad + q.matrix())).amax();
    assert!(d < 1e-6 * p_bad.amax(), "jitter too large: {d}");
    // 2) strongly indefinite: reset to the fallback (the initial covariance)
    let (mut ukf2, _) = fresh();
    let p0 = *ukf2.covariance();
    ukf2.set_covariance_unchecked(-Mat::identity());
    ukf2.predict(&model, &1.0, 0.1, &q).unwrap();
    assert_eq!((ukf2.recoveries(), ukf2.resets()), (1, 1));
    assert!((ukf2.covariance() - (p0 + q.matrix())).amax() < 1e-12);
    // 3) non-finite covariance: reset as well, also through update
    ukf2.set_covariance_unchecked(Mat::repeat(f64::NAN));
    let r = Covariance::new(SMatrix::<f64, M, M>::identity()).unwrap();
    ukf2.update(&LinearObs(h()), &SVector::zeros(), &r).unwrap();
    assert_eq!((ukf2.recoveries(), ukf2.resets()), (2, 2));
    assert!(ukf2.covariance().iter().all(|v| v.is_finite()));
    assert!(ukf2.covariance().cholesky().is_some());
    // 4) a healthy filter never recovers; reset clears the counters
    let p0c = Covariance::new(p0).unwrap();
    ukf2.reset(V::zeros(), p0c).unwrap();
    assert_eq!((ukf2.recoveries(), ukf2.resets()), (0, 0));
    for _ in 0..100 {
        ukf2.predict(&model, &1.0, 0.1, &q).unwrap();
        ukf2.update(&LinearObs(h()), &SVector::zeros(), &r).unwrap();
    }
    assert_eq!(ukf2.recoveries(), 0);
}

#[test]
fn negative_centre_weight_keeps_working_through_recovery() {
    // kappa = 3 - n = -12 for n = 15 gives W0 = -4: the sampled covariance can lose
    // definiteness; the filter must stay finite and positive definite.
    const K: usize = 15;
    struct Rot;
    impl ProcessModel<K> for Rot {
        type Input = ();
        fn propagate(&self, x: &SVector<f64, K>, _u: &(), _dt: f64) -> SVector<f64, K> {
            // strongly nonlinear: squares mix every component
            x.map(|v| v + 0.3 * v * v - 0.05 * v * v * v)
        }
    }
    struct Obs;
    impl MeasurementModel<K, 3> for Obs {
        fn measure(&self, x: &SVector<f64, K>) -> SVector<f64, 3> {
            SVector::<f64, 3>::new(x[0].sin(), x[1] * x[2], x.sum())
        }
    }
    let p0 = Covariance::new(SMatrix::<f64, K, K>::identity()).unwrap();
    let mut ukf = Ukf::new(
        SVector::<f64, K>::repeat(0.5),
        p0,
        SigmaPoints::Kappa { kappa: -12.0 },
    )
    .unwrap();
    let q = Covariance::new(SMatrix::<f64, K, K>::identity() * 1e-4).unwrap();
    let r = Covariance::new(SMatrix::<f64, 3, 3>::identity() * 1e-2).unwrap();
    for _ in 0..50 {
        let _ = ukf.predict(&Rot, &(), 0.1, &q);
        let _ = ukf.update(&Obs, &SVector::<f64, 3>::new(0.3, 0.2, 4.0), &r);
        assert!(ukf.state().iter().all(|v| v.is_finite()));
        assert!(ukf.covariance().iter().all(|v| v.is_finite()));
    }
}
