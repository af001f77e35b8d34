//! The starts of a study: their kinds ([`StartKind`]), the seeded random draws and the
//! named corners.

use super::settings::EnvelopeSettings;
use nalgebra::Vector3;
use quad_dyn::{Reference, State};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
pub(super) fn corner(s: &EnvelopeSettings, kind: StartKind) -> Start {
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

/// Number of starts of a study: the random ones, then the named corners if asked for.
pub fn start_count(s: &EnvelopeSettings) -> usize {
    s.starts
        + if s.corners {
            StartKind::ALL.len() - 1
        } else {
            0
        }
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_dyn::StateExt;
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
}
