//! The ultimate-bound sweep (report 4.5 / 6.6, `quad_ctrl::studies::bound`): against linear
//! theory for the LQR (mean V against trace(P S), V growing as sigma^2), and the refusal
//! of closed loops that are not asymptotically stable.

use quad_ctrl::factory::{FactoryError, OptValue};
use quad_ctrl::studies::bound::{ultimate_bound, BoundSettings};
use quad_ctrl::CtrlError;

#[test]
fn ultimate_bound_matches_linear_theory_for_lqr() {
    let sigmas = [0.01, 0.05];
    let settings = BoundSettings {
        duration: 40.0,
        ..BoundSettings::default()
    };
    let r = ultimate_bound("lqr", &sigmas, &settings).unwrap();
    #[allow(clippy::needless_range_loop)]
    for i in 0..sigmas.len() {
        let ratio = r.mean_v[i] / r.predicted[i];
        eprintln!(
            "sigma {} mean {} predicted {} ratio {ratio} bound {}",
            sigmas[i], r.mean_v[i], r.predicted[i], r.bound[i]
        );
        assert!((0.7..1.3).contains(&ratio), "mean V / trace(PS) = {ratio}");
        assert!(r.bound[i] >= r.mean_v[i]);
    }
    // V scales with sigma^2: (0.05 / 0.01)^2 = 25
    let scale = r.mean_v[1] / r.mean_v[0];
    assert!((15.0..40.0).contains(&scale), "scale {scale}");
    assert!(ultimate_bound("lqr", &[], &settings).is_err());
    assert!(ultimate_bound("nope", &[0.1], &settings).is_err());
}

/// The bound needs an asymptotically stable closed loop. ANDI on the report's
/// measurement set (velocities and rates only) does not feed position back, so its
/// closed-loop linearization has eigenvalues at 1: the sweep must refuse with a setting
/// error that says why, not fail numerically or return numbers.
#[test]
fn ultimate_bound_refuses_a_closed_loop_that_is_not_asymptotically_stable() {
    let mut settings = BoundSettings {
        duration: 6.0,
        settle: 1.0,
        ..BoundSettings::default()
    };
    assert!(ultimate_bound("andi", &[0.01], &settings).is_ok());
    settings
        .options
        .insert("measurement", OptValue::Str("report".into()));
    match ultimate_bound("andi", &[0.01], &settings) {
        Err(FactoryError::Ctrl(CtrlError::InvalidSetting {
            name: "controller",
            reason,
        })) => assert!(reason.contains("not asymptotically stable"), "{reason}"),
        other => panic!("expected a setting error, got {other:?}"),
    }
}
