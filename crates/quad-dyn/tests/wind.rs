//! Disturbances: seeded determinism, statistics, the report's gust, validation.

use core::f64::consts::PI;
use nalgebra::Vector3;
use quad_dyn::{BandLimited, Disturbance, DynError, ForceNoise, WindProfile};

fn sequence(d: &mut Disturbance, n: usize) -> Vec<[u64; 3]> {
    (0..n)
        .map(|k| {
            let f = d.step_force(k as f64 * 1e-3);
            [f.x.to_bits(), f.y.to_bits(), f.z.to_bits()]
        })
        .collect()
}

fn band(seed: u64) -> Disturbance {
    Disturbance::from_profile(WindProfile::Band(
        BandLimited::new(Vector3::new(1.0, 2.0, 0.5), 0.5, seed).unwrap(),
    ))
}

fn noisy(seed: u64) -> Disturbance {
    Disturbance::report_gust().with_noise(0.4, seed).unwrap()
}

#[test]
fn same_seed_same_bits_different_seed_differs() {
    for make in [band as fn(u64) -> Disturbance, noisy] {
        let a = sequence(&mut make(42), 5000);
        let b = sequence(&mut make(42), 5000);
        assert_eq!(a, b);
        let c = sequence(&mut make(43), 5000);
        let same = a.iter().zip(&c).filter(|(x, y)| x == y).count();
        assert!(same < 10, "{same} identical samples across seeds");
    }
    // a cloned disturbance continues the same sequence
    let mut d = noisy(1);
    sequence(&mut d, 100);
    let mut e = d.clone();
    assert_eq!(sequence(&mut d, 100), sequence(&mut e, 100));
}

#[test]
fn band_limited_has_the_requested_rms() {
    let rms = Vector3::new(1.0, 2.0, 0.5);
    let b = BandLimited::new(rms, 0.5, 9).unwrap();
    let n = 200_000;
    let dt = 0.05; // 10 000 s
    let mut ms = Vector3::zeros();
    let mut mean = Vector3::zeros();
    for k in 0..n {
        let f = b.force(k as f64 * dt);
        ms += f.component_mul(&f) / n as f64;
        mean += f / n as f64;
    }
    for i in 0..3 {
        let got = ms[i].sqrt();
        assert!((got / rms[i] - 1.0).abs() < 0.1, "axis {i}: rms {got}");
        assert!(mean[i].abs() < 0.1 * rms[i], "axis {i}: mean {}", mean[i]);
    }
    // smooth: |dF/dt| <= 2 pi cutoff * sum of amplitudes
    let bound = 2.0 * PI * 0.5 * 2.0 * (2.0 * 16.0f64).sqrt();
    for k in 0..10_000 {
        let t = k as f64 * 0.01;
        let d = (b.force(t + 1e-4) - b.force(t)) / 1e-4;
        assert!(d.amax() <= bound);
    }
}

#[test]
fn noise_has_the_requested_sigma() {
    let mut noise = ForceNoise::new(0.3, 5).unwrap();
    let n = 100_000;
    let (mut s, mut s2) = (Vector3::zeros(), Vector3::zeros());
    for _ in 0..n {
        let f = noise.sample();
        s += f;
        s2 += f.component_mul(&f);
    }
    for i in 0..3 {
        let mean = s[i] / n as f64;
        let sd = (s2[i] / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.005, "axis {i}: mean {mean}");
        assert!((sd / 0.3 - 1.0).abs() < 0.02, "axis {i}: sd {sd}");
    }
}

#[test]
fn report_gust_is_eq_5_15() {
    let mut d = Disturbance::report_gust();
    for k in 0..1000 {
        let t = k as f64 * 0.1;
        let f = d.step_force(t);
        let expect = 5.0 * (2.0 * PI * t / 50.0).sin();
        assert!((f - Vector3::new(expect, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(f, d.mean_force(t));
    }
    assert!((d.step_force(12.5).x - 5.0).abs() < 1e-12);
    assert_eq!(Disturbance::none().step_force(3.0), Vector3::zeros());
    let c = Vector3::new(1.0, -2.0, 0.5);
    assert_eq!(
        Disturbance::from_profile(WindProfile::Constant(c)).step_force(7.0),
        c
    );
}

#[test]
fn invalid_disturbances_are_rejected() {
    assert!(matches!(
        BandLimited::new(Vector3::new(-1.0, 0.0, 0.0), 1.0, 0),
        Err(DynError::InvalidArgument { name: "rms", .. })
    ));
    assert!(BandLimited::new(Vector3::new(f64::NAN, 0.0, 0.0), 1.0, 0).is_err());
    assert!(BandLimited::new(Vector3::repeat(1.0), 0.0, 0).is_err());
    assert!(BandLimited::new(Vector3::repeat(1.0), f64::INFINITY, 0).is_err());
    assert!(ForceNoise::new(-0.1, 0).is_err());
    assert!(ForceNoise::new(f64::NAN, 0).is_err());
    assert!(Disturbance::none().with_noise(f64::INFINITY, 0).is_err());
    assert!(ForceNoise::new(0.0, 0).is_ok());
}
