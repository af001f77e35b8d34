//! ANDI at hover on S1's sensor noise, no wind (issue 11): the true roll and pitch stay
//! within 0.01 rad RMS over t = 5-20 s. The same run as Python's
//! `quadrs.simulate("andi", duration=20.0, wind="none", reference=(0.0, 0.0, 10.0),
//! x0=[0, 0, 10] + [0] * 9)`, on a few seeds; the settings of before (the report's
//! random-walk wind model and NDI's outer-loop gains) are run beside it to show that
//! the test tells them apart (they wobbled 0.067 rad RMS).

use quad_ctrl::factory::{ControllerKind, ControllerSpec, OptValue, Options, Setup};
use quad_ctrl::sim::{simulate, Scenario, WindSpec};
use quad_dyn::prelude::*;
use quad_dyn::{AnyReference, Hover, Reference};

/// RMS (rad) of the true roll and of the true pitch over t in [5, 20] s.
fn wobble(seed: u64, options: Options) -> (f64, f64) {
    let mut sc = Scenario::s1();
    sc.duration = 20.0;
    sc.seed = seed;
    sc.wind = WindSpec::None;
    sc.reference = AnyReference::Hover(Hover {
        pos: Vector3::new(0.0, 0.0, 10.0),
        yaw: 0.0,
    });
    sc.x0 = sc.reference.sample(0.0).state();
    let setup = Setup::from_scenario(&sc);
    let spec = ControllerSpec::parse(ControllerKind::Andi, &setup, options).unwrap();
    let mut c = spec.build(&setup).unwrap();
    let r = simulate(c.as_mut(), &sc).unwrap();
    assert!(r.lost.is_none() && !r.diverged);
    let (mut roll, mut pitch, mut n) = (0.0, 0.0, 0.0);
    for (x, t) in r.log.x.iter().zip(&r.log.t) {
        if *t >= 5.0 {
            roll += x[6] * x[6];
            pitch += x[7] * x[7];
            n += 1.0;
        }
    }
    assert!(n > 700.0, "{n} samples");
    ((roll / n).sqrt(), (pitch / n).sqrt())
}

#[test]
fn andi_hover_roll_and_pitch_within_10_mrad_rms() {
    for seed in 0..3 {
        let (roll, pitch) = wobble(seed, Options::new());
        println!("seed {seed}: true roll RMS {roll:.4} rad, pitch RMS {pitch:.4} rad");
        assert!(roll <= 0.01 && pitch <= 0.01, "seed {seed}: {roll} {pitch}");
    }
}

fn options(pairs: &[(&str, OptValue)]) -> Options {
    let mut o = Options::new();
    for (k, v) in pairs {
        o.insert(*k, v.clone());
    }
    o
}

/// The settings of before fail the bound; each of the two main changes alone does not
/// reach it either (the table in docs/controllers.md, printed with `--nocapture`).
#[test]
fn the_settings_of_before_fail_it() {
    let rw = ("wind_model", OptValue::Str("random_walk".into()));
    let ndi_gains = [
        ("kp", OptValue::Float(48.0)),
        ("kv", OptValue::Float(12.0)),
        ("ki", OptValue::Float(64.0)),
    ];
    let no_ff = ("attitude_feedforward", OptValue::Bool(false));
    let before: Vec<_> = ndi_gains
        .iter()
        .cloned()
        .chain([rw.clone(), no_ff])
        .collect();
    let rows = [
        ("before (random walk, NDI gains)", options(&before)),
        ("random walk, ANDI gains", options(&[rw])),
        ("integrated random walk, NDI gains", options(&ndi_gains)),
        ("default (integrated, ANDI gains)", Options::new()),
    ];
    let mut got = Vec::new();
    for (name, o) in rows {
        let (roll, pitch) = wobble(0, o);
        println!("| {name} | {roll:.4} | {pitch:.4} |");
        got.push(roll.max(pitch));
    }
    assert!(got[0] > 0.03, "{got:?}");
    assert!(got[1] > 0.01 && got[2] > 0.01, "{got:?}");
}
