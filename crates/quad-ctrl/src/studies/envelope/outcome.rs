//! How a start is judged against its nominal run ([`judge`], [`Outcome`], [`Failure`])
//! and the exclusion rule ([`excluded`]).

use super::settings::EnvelopeSettings;
use super::start::Start;
use crate::control::envelope::tilt;
use crate::sim::{LossReason, SimResult};
use quad_dyn::{Reference, StateExt};

/// Why a start was not recovered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Failure {
    /// Tilt reached `pi/2`.
    Flipped,
    /// The supervision ended the run.
    Lost(LossReason),
    /// Over the last window, farther than the tolerance from the nominal run.
    NotConverged,
    /// Tilt beyond `max_tilt + tilt_margin` after the grace.
    TiltExceeded,
    /// The nominal run itself was lost (the start cannot be judged).
    NominalLost,
}

impl Failure {
    /// Lower-case name (`"flipped"`, `"lost:"` and the supervision's reason, `"not_converged"`,
    /// `"tilt_exceeded"`, `"nominal_lost"`).
    pub fn name(&self) -> String {
        match self {
            Self::Flipped => "flipped".into(),
            Self::Lost(r) => format!("lost:{}", r.as_str()),
            Self::NotConverged => "not_converged".into(),
            Self::TiltExceeded => "tilt_exceeded".into(),
            Self::NominalLost => "nominal_lost".into(),
        }
    }
}

/// The outcome of one start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// The start.
    pub start: Start,
    /// Excluded by the stated rule (module documentation); not counted in the rates.
    pub excluded: bool,
    /// Recovered (every criterion of the module documentation).
    pub recovered: bool,
    /// Why not, if not.
    pub failure: Option<Failure>,
    /// First time after which the position stays within the tolerance of the nominal
    /// run to the end (s after `t0`); `None` if it never does.
    pub recovery_time: Option<f64>,
    /// Largest tilt over the run (rad).
    pub peak_tilt: f64,
    /// Largest tilt after the grace (rad).
    pub late_tilt: f64,
    /// Largest distance to the nominal run over the last window (m).
    pub final_error: f64,
}

/// The exclusion rule (module documentation) for a controller with vertical-speed bound
/// `vz_max` (m/s): true when a vehicle at `vz_max` from the start altitude does not meet
/// the reference altitude within `exclusion_time`.
pub fn excluded(s: &EnvelopeSettings, start: &Start, vz_max: Option<f64>) -> bool {
    let Some(vz) = vz_max else {
        return false;
    };
    let z0 = start.x0[2];
    let gap = |t: f64| s.reference.sample(start.t0 + t).pos[2] - z0;
    let dir = gap(0.0).signum();
    // sampled at 10 ms: does the vehicle's altitude reach the reference's within the time?
    let steps = (s.exclusion_time / 0.01).ceil() as usize;
    !(0..=steps).any(|i| {
        let t = i as f64 * 0.01;
        (gap(t) - dir * vz * t) * dir <= 0.0
    })
}

/// Judge a run against its nominal run (module documentation).
pub fn judge(
    s: &EnvelopeSettings,
    start: &Start,
    run: &SimResult,
    nominal: &SimResult,
    max_tilt: f64,
    excluded: bool,
) -> Outcome {
    let log = &run.log;
    let tilts: Vec<f64> = log.x.iter().map(tilt).collect();
    let peak_tilt = tilts.iter().copied().fold(0.0, f64::max);
    let grace_steps = log
        .t
        .iter()
        .take_while(|t| **t - start.t0 < s.tilt_grace)
        .count();
    let late_tilt = tilts[grace_steps.min(tilts.len())..]
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let n = log.len().min(nominal.log.len());
    let dist: Vec<f64> = (0..n)
        .map(|k| (log.x[k].position() - nominal.log.x[k].position()).norm())
        .collect();
    let window_start = log
        .t
        .iter()
        .take(n)
        .take_while(|t| **t - start.t0 < s.duration - s.settle_window)
        .count();
    let final_error = dist[window_start.min(n)..]
        .iter()
        .copied()
        .fold(0.0, f64::max);
    let recovery_time = dist
        .iter()
        .rposition(|d| *d > s.tolerance)
        .map_or(Some(0.0), |k| (k + 1 < n).then(|| log.t[k + 1] - start.t0));
    let failure = if peak_tilt >= core::f64::consts::FRAC_PI_2 {
        Some(Failure::Flipped)
    } else if let Some(l) = run.lost {
        Some(Failure::Lost(l.reason))
    } else if nominal.lost.is_some() {
        Some(Failure::NominalLost)
    } else if late_tilt > max_tilt + s.tilt_margin {
        Some(Failure::TiltExceeded)
    } else if final_error > s.tolerance || n < nominal.log.len() {
        Some(Failure::NotConverged)
    } else {
        None
    };
    Outcome {
        start: *start,
        excluded,
        recovered: failure.is_none(),
        failure,
        recovery_time: if failure.is_none() {
            recovery_time
        } else {
            None
        },
        peak_tilt,
        late_tilt,
        final_error,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::envelope::start::{corner, StartKind};
    #[test]
    fn exclusion_rule() {
        let s = EnvelopeSettings::default();
        let below = corner(&s, StartKind::Below);
        // 10 m at 1.5 m/s: 6.7 s, recoverable
        assert!(!excluded(&s, &below, Some(1.5)));
        // at 0.5 m/s: 20 s
        assert!(excluded(&s, &below, Some(0.5)));
        assert!(!excluded(&s, &below, None));
    }
}
