//! The envelope study: does a controller recover from hard starts across a stated
//! envelope, and how?
//!
//! # Starts ([`EnvelopeSettings`], seeded)
//! Per reference (a hover point or the figure-8), each start is the reference state at a
//! start time `t0` plus an offset:
//! * position offset uniform in the ball of radius `position_radius` (10 m);
//! * velocity offset uniform in the ball of radius `velocity_radius` (5 m/s);
//! * roll and pitch uniform in `+-max_angle` (0.6 rad), Euler rates uniform in
//!   `+-max_rate` (3 rad/s), yaw uniform in `(-pi, pi]`;
//! * `t0` uniform in `[0, t0_max)` (100 s), so the start meets the gust (S1's, on by
//!   default) at any phase and the figure-8 anywhere on its path;
//!
//! plus the named corners of [`StartKind`] (far away moving away with and against the
//! gust's peak, below, above falling, climbing, tumbling, yawed).
//!
//! # Recovered ([`Outcome`])
//! Each start is flown for `duration` (25 s) and compared with the same controller's
//! **nominal run**: the same scenario and `t0`, started on the reference. A start is
//! recovered when
//! 1. the vehicle never flips (tilt `< pi/2` throughout),
//! 2. the supervision ([`crate::sim::monitor`]) never ends the run,
//! 3. over the last `settle_window` (5 s) the position stays within `tolerance` (0.3 m)
//!    of the nominal run's,
//! 4. after the first `tilt_grace` (1 s) the tilt stays within the controller's
//!    `max_tilt + tilt_margin` (0.05 rad).
//!
//! Comparing with the nominal run rather than the reference keeps a controller's own
//! steady tracking error under the gust out of the recovery test.
//!
//! # Excluded starts (a stated rule, never by hand)
//! A start that no controller can recover within a controller's configured limits in
//! `exclusion_time` (15 s) is excluded for that controller: with a vertical-speed bound
//! `vz_max` (the MPC with state constraints), when a vehicle moving vertically at
//! `vz_max` toward the reference altitude from the start altitude does not meet the
//! reference's altitude within 15 s. (The tilt limit allows horizontal accelerations of
//! `g tan(max_tilt)` = 22 m/s^2 at the default, which closes 10 m at 5 m/s in under 2 s,
//! so it excludes nothing.)

use crate::control::envelope::tilt;
use crate::error::CtrlError;
use crate::factory::{build, ControllerKind, ControllerSpec, FactoryError, Options, Setup};
use crate::sim::{simulate_with, Cancel, LossReason, Scenario, SimResult, WindSpec};
use nalgebra::Vector3;
use quad_dyn::{AnyReference, Hover, Reference, State, StateExt};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The kinds of start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StartKind {
    /// Drawn uniformly from the envelope.
    Random,
    /// 10 m away along +x moving away at 5 m/s, at the gust's +x peak (the gust pushes
    /// it further away).
    FarWithGust,
    /// 10 m away along -x moving away at 5 m/s, at the gust's +x peak (moving against it).
    FarAgainstGust,
    /// 10 m below, at rest.
    Below,
    /// 10 m above, falling at 5 m/s.
    AboveFalling,
    /// 8 m above, climbing at 4 m/s.
    Climbing,
    /// Roll and pitch at +0.6 rad, every Euler rate at +3 rad/s.
    Tumbling,
    /// Roll +0.6, pitch -0.6 rad, Euler rates (-3, +3, -3) rad/s.
    TumblingMixed,
    /// On the reference, yawed 170 degrees.
    Yawed,
}

impl StartKind {
    /// Every kind, random first.
    pub const ALL: [Self; 9] = [
        Self::Random,
        Self::FarWithGust,
        Self::FarAgainstGust,
        Self::Below,
        Self::AboveFalling,
        Self::Climbing,
        Self::Tumbling,
        Self::TumblingMixed,
        Self::Yawed,
    ];

    /// Lower-case name.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Random => "random",
            Self::FarWithGust => "far_with_gust",
            Self::FarAgainstGust => "far_against_gust",
            Self::Below => "below",
            Self::AboveFalling => "above_falling",
            Self::Climbing => "climbing",
            Self::Tumbling => "tumbling",
            Self::TumblingMixed => "tumbling_mixed",
            Self::Yawed => "yawed",
        }
    }
}

/// One start: when, and the state offset from the reference state at `t0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Start {
    /// Kind.
    pub kind: StartKind,
    /// Start time (s).
    pub t0: f64,
    /// Initial state (absolute).
    pub x0: State,
}

/// Settings of the study (module documentation), with their defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSettings {
    /// Reference. Default: hover at (0, 0, 10) m.
    pub reference: AnyReference,
    /// Random starts. Default 1000.
    pub starts: usize,
    /// Add the named corners. Default true.
    pub corners: bool,
    /// Seed of the starts and of every run's random sources. Default 0.
    pub seed: u64,
    /// Run length (s). Default 25.
    pub duration: f64,
    /// Window at the end of the run over which the position is compared (s). Default 5.
    pub settle_window: f64,
    /// Largest distance from the nominal run over the window (m). Default 0.3.
    pub tolerance: f64,
    /// Time after the start before the tilt is checked (s). Default 1.
    pub tilt_grace: f64,
    /// Tilt allowed beyond the controller's `max_tilt` after the grace (rad). Default 0.05.
    pub tilt_margin: f64,
    /// Radius of the position-offset ball (m). Default 10.
    pub position_radius: f64,
    /// Radius of the velocity-offset ball (m/s). Default 5.
    pub velocity_radius: f64,
    /// Bound of the roll and pitch offsets (rad). Default 0.6.
    pub max_angle: f64,
    /// Bound of the Euler-rate offsets (rad/s). Default 3.
    pub max_rate: f64,
    /// Start times are drawn in `[0, t0_max)` (s). Default 100.
    pub t0_max: f64,
    /// The disturbance. Default: S1's gust.
    pub wind: WindSpec,
    /// Rotor lag of the plant (s). Default 0.
    pub motor_tau: f64,
    /// Time within which the exclusion rule asks a start to be recoverable (s). Default 15.
    pub exclusion_time: f64,
    /// Controller options ([`crate::factory`]).
    pub options: Options,
}

impl Default for EnvelopeSettings {
    fn default() -> Self {
        Self {
            reference: AnyReference::Hover(Hover {
                pos: Vector3::new(0.0, 0.0, 10.0),
                yaw: 0.0,
            }),
            starts: 1000,
            corners: true,
            seed: 0,
            duration: 25.0,
            settle_window: 5.0,
            tolerance: 0.3,
            tilt_grace: 1.0,
            tilt_margin: 0.05,
            position_radius: 10.0,
            velocity_radius: 5.0,
            max_angle: 0.6,
            max_rate: 3.0,
            t0_max: 100.0,
            wind: WindSpec::Sine,
            motor_tau: 0.0,
            exclusion_time: 15.0,
            options: Options::new(),
        }
    }
}

/// Largest number of random starts of one study.
pub const MAX_STARTS: usize = 1_000_000;

impl EnvelopeSettings {
    /// Check every setting.
    pub fn validate(&self) -> Result<(), CtrlError> {
        let bad = |name, reason| Err(CtrlError::InvalidSetting { name, reason });
        if self.starts > MAX_STARTS {
            return bad("starts", "must be <= 1000000");
        }
        if self.starts == 0 && !self.corners {
            return bad("starts", "no start at all: starts = 0 and no corners");
        }
        for (name, v) in [
            ("duration", self.duration),
            ("settle_window", self.settle_window),
            ("tolerance", self.tolerance),
            ("exclusion_time", self.exclusion_time),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, "must be finite and > 0");
            }
        }
        for (name, v) in [
            ("tilt_grace", self.tilt_grace),
            ("tilt_margin", self.tilt_margin),
            ("position_radius", self.position_radius),
            ("velocity_radius", self.velocity_radius),
            ("max_angle", self.max_angle),
            ("max_rate", self.max_rate),
            ("t0_max", self.t0_max),
            ("motor_tau", self.motor_tau),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, "must be finite and >= 0");
            }
        }
        if self.settle_window >= self.duration || self.tilt_grace >= self.duration {
            return bad(
                "settle_window",
                "settle_window and tilt_grace must be shorter than the duration",
            );
        }
        if self.max_angle >= 1.5 {
            return bad("max_angle", "must be < 1.5 rad (the Euler singularity)");
        }
        Ok(())
    }

    /// The scenario of a start: S1's plant, sensors and timing with this study's
    /// reference, wind, rotor lag, duration and seed.
    pub fn scenario(&self, start: &Start) -> Scenario {
        Scenario {
            reference: self.reference,
            wind: self.wind,
            motor_tau: self.motor_tau,
            duration: self.duration,
            seed: self.seed,
            t0: start.t0,
            x0: start.x0,
            ..Scenario::s1()
        }
    }

    /// The nominal start for `start`: the same `t0`, on the reference.
    pub fn nominal(&self, start: &Start) -> Start {
        Start {
            kind: start.kind,
            t0: start.t0,
            x0: self.reference.sample(start.t0).state(),
        }
    }
}

/// Uniform in the ball of radius `r` (m or m/s).
fn in_ball(rng: &mut ChaCha8Rng, r: f64) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if v.norm_squared() <= 1.0 {
            return v * r;
        }
    }
}

/// The starts of a study, in order: the random ones (seeded), then the corners.
pub fn starts(s: &EnvelopeSettings) -> Vec<Start> {
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed ^ 0x00E7_E10F_E5EE_D5ED);
    let mut out = Vec::with_capacity(s.starts + StartKind::ALL.len());
    for _ in 0..s.starts {
        let t0 = rng.random_range(0.0..1.0) * s.t0_max;
        let mut x = s.reference.sample(t0).state();
        let dp = in_ball(&mut rng, s.position_radius);
        let dv = in_ball(&mut rng, s.velocity_radius);
        for i in 0..3 {
            x[i] += dp[i];
            x[3 + i] += dv[i];
        }
        x[6] = rng.random_range(-s.max_angle..=s.max_angle);
        x[7] = rng.random_range(-s.max_angle..=s.max_angle);
        // yaw in (-pi, pi]
        x[8] = core::f64::consts::PI - rng.random_range(0.0..core::f64::consts::TAU);
        for i in 9..12 {
            x[i] = rng.random_range(-s.max_rate..=s.max_rate);
        }
        out.push(Start {
            kind: StartKind::Random,
            t0,
            x0: x,
        });
    }
    if s.corners {
        for kind in StartKind::ALL.into_iter().skip(1) {
            out.push(corner(s, kind));
        }
    }
    out
}

/// A named corner start.
fn corner(s: &EnvelopeSettings, kind: StartKind) -> Start {
    // the gust F_x = 5 sin(2 pi t / 50) peaks along +x at t = 12.5 s
    let (t0, dp, dv) = match kind {
        StartKind::FarWithGust => (12.5, Vector3::x() * 10.0, Vector3::x() * 5.0),
        StartKind::FarAgainstGust => (12.5, -Vector3::x() * 10.0, -Vector3::x() * 5.0),
        StartKind::Below => (30.0, -Vector3::z() * 10.0, Vector3::zeros()),
        StartKind::AboveFalling => (30.0, Vector3::z() * 10.0, -Vector3::z() * 5.0),
        StartKind::Climbing => (30.0, Vector3::z() * 8.0, Vector3::z() * 4.0),
        _ => (30.0, Vector3::zeros(), Vector3::zeros()),
    };
    let mut x = s.reference.sample(t0).state();
    for i in 0..3 {
        x[i] += dp[i];
        x[3 + i] += dv[i];
    }
    let (a, r) = (s.max_angle, s.max_rate);
    match kind {
        StartKind::Tumbling => {
            x[6] = a;
            x[7] = a;
            x[9] = r;
            x[10] = r;
            x[11] = r;
        }
        StartKind::TumblingMixed => {
            x[6] = a;
            x[7] = -a;
            x[9] = -r;
            x[10] = r;
            x[11] = -r;
        }
        StartKind::Yawed => x[8] += 170f64.to_radians(),
        _ => {}
    }
    Start { kind, t0, x0: x }
}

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

/// Per-kind counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindSummary {
    /// Kind.
    pub kind: StartKind,
    /// Starts of this kind, excluded ones included.
    pub starts: usize,
    /// Excluded by the rule.
    pub excluded: usize,
    /// Recovered.
    pub recovered: usize,
}

impl KindSummary {
    /// Recovered share of the starts that were not excluded (1 when there are none).
    pub fn rate(&self) -> f64 {
        let n = self.starts - self.excluded;
        if n == 0 {
            1.0
        } else {
            self.recovered as f64 / n as f64
        }
    }
}

/// The study's result.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeResult {
    /// Controller name.
    pub controller: String,
    /// One outcome per start, in the order of [`starts`].
    pub outcomes: Vec<Outcome>,
}

impl EnvelopeResult {
    /// Counts per kind of start (kinds with no start left out).
    pub fn summary(&self) -> Vec<KindSummary> {
        StartKind::ALL
            .iter()
            .filter_map(|&kind| {
                let of: Vec<&Outcome> = self
                    .outcomes
                    .iter()
                    .filter(|o| o.start.kind == kind)
                    .collect();
                (!of.is_empty()).then(|| KindSummary {
                    kind,
                    starts: of.len(),
                    excluded: of.iter().filter(|o| o.excluded).count(),
                    recovered: of.iter().filter(|o| o.recovered && !o.excluded).count(),
                })
            })
            .collect()
    }

    /// Recovered share of every start that was not excluded.
    pub fn rate(&self) -> f64 {
        let judged: Vec<&Outcome> = self.outcomes.iter().filter(|o| !o.excluded).collect();
        if judged.is_empty() {
            1.0
        } else {
            judged.iter().filter(|o| o.recovered).count() as f64 / judged.len() as f64
        }
    }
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

/// Fly one start and its nominal run with controller `name` and judge it.
pub fn fly(
    name: &str,
    s: &EnvelopeSettings,
    start: &Start,
    cancel: &Cancel,
) -> Result<Outcome, FactoryError> {
    let kind = ControllerKind::from_name(name)?;
    let sc = s.scenario(start);
    let setup = Setup::from_scenario(&sc);
    let spec = ControllerSpec::parse(kind, &setup, s.options.clone())?;
    let max_tilt = spec.max_tilt().unwrap_or(core::f64::consts::FRAC_PI_2);
    let mut ctrl = spec.build(&setup)?;
    let run = simulate_with(ctrl.as_mut(), &sc, cancel)?;
    let nominal_sc = s.scenario(&s.nominal(start));
    let mut nominal_ctrl = build(name, &Setup::from_scenario(&nominal_sc), s.options.clone())?;
    let nominal = simulate_with(nominal_ctrl.as_mut(), &nominal_sc, cancel)?;
    Ok(judge(
        s,
        start,
        &run,
        &nominal,
        max_tilt,
        excluded(s, start, spec.vz_max()),
    ))
}

/// Run the study for controller `name` on `workers` threads (`None`: one per core),
/// stopping with [`CtrlError::Interrupted`] when `cancel` is raised.
pub fn envelope(
    name: &str,
    s: &EnvelopeSettings,
    workers: Option<usize>,
    cancel: &Cancel,
) -> Result<EnvelopeResult, FactoryError> {
    envelope_range(
        name,
        s,
        0..start_count(s),
        workers,
        cancel,
        &AtomicUsize::new(0),
    )
}

/// Number of starts of a study: the random ones, then the named corners if asked for.
pub fn start_count(s: &EnvelopeSettings) -> usize {
    s.starts
        + if s.corners {
            StartKind::ALL.len() - 1
        } else {
            0
        }
}

/// [`envelope`] for the starts `range` of [`starts`] only (a batch of a study split
/// across processes or machines), counting the finished starts in `done`.
///
/// A start's two flights depend only on the settings and the start itself (every run
/// uses the study's seed), so the outcomes of consecutive ranges, concatenated, are those
/// of the whole study bit for bit, whatever the split. The controller is checked even for
/// an empty range.
pub fn envelope_range(
    name: &str,
    s: &EnvelopeSettings,
    range: Range<usize>,
    workers: Option<usize>,
    cancel: &Cancel,
    done: &AtomicUsize,
) -> Result<EnvelopeResult, FactoryError> {
    s.validate()?;
    if range.start > range.end || range.end > start_count(s) {
        return Err(CtrlError::InvalidSetting {
            name: "range",
            reason: "must lie within the study's starts",
        }
        .into());
    }
    // a bad controller name or option fails once, before any flight
    ControllerSpec::parse(
        ControllerKind::from_name(name)?,
        &Setup::from_scenario(&s.scenario(&corner(s, StartKind::Yawed))),
        s.options.clone(),
    )?
    .validate()?;
    let all = starts(s);
    let work = || {
        all[range.clone()]
            .par_iter()
            .map(|st| {
                let o = fly(name, s, st, cancel);
                done.fetch_add(1, Ordering::Relaxed);
                o
            })
            .collect::<Result<Vec<_>, _>>()
    };
    let outcomes = super::on_workers(workers, work)?;
    Ok(EnvelopeResult {
        controller: name.to_string(),
        outcomes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_are_seeded_inside_the_envelope_and_corners_are_named() {
        let s = EnvelopeSettings {
            starts: 200,
            ..Default::default()
        };
        let a = starts(&s);
        assert_eq!(a, starts(&s));
        assert_eq!(a.len(), 200 + StartKind::ALL.len() - 1);
        for st in a.iter().filter(|st| st.kind == StartKind::Random) {
            let r = s.reference.sample(st.t0).state();
            assert!((st.x0.position() - r.position()).norm() <= 10.0);
            assert!((st.x0.velocity() - r.velocity()).norm() <= 5.0);
            assert!(st.x0[6].abs() <= 0.6 && st.x0[7].abs() <= 0.6);
            assert!(st.x0[8] > -core::f64::consts::PI && st.x0[8] <= core::f64::consts::PI);
            assert!((9..12).all(|i| st.x0[i].abs() <= 3.0));
            assert!((0.0..100.0).contains(&st.t0));
        }
        let b = starts(&EnvelopeSettings {
            seed: 1,
            ..s.clone()
        });
        assert_ne!(a[0], b[0]);
    }

    #[test]
    fn ranges_concatenate_to_the_whole_study() {
        let s = EnvelopeSettings {
            starts: 3,
            duration: 3.0,
            settle_window: 1.0,
            ..Default::default()
        };
        let n = start_count(&s);
        assert_eq!(n, starts(&s).len());
        let whole = envelope("lqr", &s, Some(2), &Cancel::never()).unwrap();
        let done = AtomicUsize::new(0);
        let mut parts = Vec::new();
        for r in [0..4, 4..4, 4..n] {
            parts.extend(
                envelope_range("lqr", &s, r, Some(1), &Cancel::never(), &done)
                    .unwrap()
                    .outcomes,
            );
        }
        assert_eq!(parts, whole.outcomes);
        assert_eq!(done.load(Ordering::Relaxed), n);
        let out = envelope_range("lqr", &s, 0..n + 1, None, &Cancel::never(), &done);
        assert!(out.is_err());
        // the controller is checked on an empty range too
        assert!(envelope_range("pid", &s, 0..0, None, &Cancel::never(), &done).is_err());
    }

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
