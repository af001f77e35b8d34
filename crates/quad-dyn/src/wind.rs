//! External forces on the centre of mass (wind), inertial frame, N.
//!
//! A [`Disturbance`] is a deterministic profile (none, constant, the report's
//! sine gust, seeded band-limited random) plus optional additive Gaussian force
//! noise (the report's ultimate-bound study). The plant samples it once per plant
//! step and holds it over the step.

use crate::error::{check_finite, DynError};
#[cfg(not(feature = "std"))]
use crate::math::Float as _;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Number of sinusoids per axis in the band-limited profile.
pub const BAND_COMPONENTS: usize = 16;

/// Deterministic part of the disturbance.
// `Band` is ~800 bytes inline; boxing it would make the profile non-`Copy` and
// put it behind a pointer on the per-step path, for no gain at this size.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WindProfile {
    /// No force.
    None,
    /// Constant force (N).
    Constant(Vector3<f64>),
    /// `F = amplitude * sin(2 pi t / period)` along `direction` (unit vector).
    /// The report's eq. 5.15 is amplitude 5 N, period 50 s, along x: [`WindProfile::report_gust`].
    Sine {
        /// Peak force (N).
        amplitude: f64,
        /// Period (s).
        period: f64,
        /// Unit direction (inertial).
        direction: Vector3<f64>,
    },
    /// Smooth band-limited random force: a seeded sum of sinusoids per axis.
    Band(BandLimited),
}

impl WindProfile {
    /// The report's gust, eq. 5.15: `F_x = 5 sin(2 pi t / 50)` N.
    pub fn report_gust() -> Self {
        Self::Sine {
            amplitude: 5.0,
            period: 50.0,
            direction: Vector3::x(),
        }
    }

    /// Force at time `t` (s).
    #[inline]
    pub fn force(&self, t: f64) -> Vector3<f64> {
        match self {
            Self::None => Vector3::zeros(),
            Self::Constant(f) => *f,
            Self::Sine {
                amplitude,
                period,
                direction,
            } => direction * (amplitude * (2.0 * core::f64::consts::PI * t / period).sin()),
            Self::Band(b) => b.force(t),
        }
    }
}

/// A smooth random force with energy spread over `(0, cutoff]` Hz.
///
/// Per axis, `F(t) = sum_k a sin(2 pi f_k t + phi_k)` with `BAND_COMPONENTS`
/// frequencies drawn uniformly in `[cutoff / 20, cutoff]` and phases uniform in
/// `[0, 2 pi)`, scaled so that each axis has RMS `rms` (N). It is stateless in
/// time, so it can be evaluated at any `t`, and bit-identical for a seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandLimited {
    freq: [[f64; BAND_COMPONENTS]; 3],
    phase: [[f64; BAND_COMPONENTS]; 3],
    amp: [f64; 3],
}

impl BandLimited {
    /// RMS force per axis `rms` (N, >= 0, length 3), cutoff frequency (Hz, > 0), seed.
    pub fn new(rms: Vector3<f64>, cutoff_hz: f64, seed: u64) -> Result<Self, DynError> {
        check_finite("rms", rms.as_slice())?;
        if rms.iter().any(|v| *v < 0.0) {
            return Err(DynError::InvalidArgument {
                name: "rms",
                value: rms.min(),
                reason: "must be >= 0",
            });
        }
        crate::error::check_positive("cutoff_hz", cutoff_hz)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut freq = [[0.0; BAND_COMPONENTS]; 3];
        let mut phase = [[0.0; BAND_COMPONENTS]; 3];
        for axis in 0..3 {
            for k in 0..BAND_COMPONENTS {
                let u: f64 = rand::Rng::random(&mut rng);
                let v: f64 = rand::Rng::random(&mut rng);
                freq[axis][k] = cutoff_hz * (0.05 + 0.95 * u);
                phase[axis][k] = 2.0 * core::f64::consts::PI * v;
            }
        }
        // each sinusoid of amplitude a has mean square a^2/2
        let scale = (2.0 / BAND_COMPONENTS as f64).sqrt();
        let amp = [rms[0] * scale, rms[1] * scale, rms[2] * scale];
        Ok(Self { freq, phase, amp })
    }

    /// Force at time `t` (s).
    #[inline]
    pub fn force(&self, t: f64) -> Vector3<f64> {
        let mut f = Vector3::zeros();
        for axis in 0..3 {
            let mut s = 0.0;
            for k in 0..BAND_COMPONENTS {
                s += (2.0 * core::f64::consts::PI * self.freq[axis][k] * t + self.phase[axis][k])
                    .sin();
            }
            f[axis] = self.amp[axis] * s;
        }
        f
    }
}

/// Additive white Gaussian force noise, a new independent sample every plant step.
#[derive(Debug, Clone)]
pub struct ForceNoise {
    /// Standard deviation per axis (N).
    pub sigma: f64,
    rng: ChaCha8Rng,
}

impl ForceNoise {
    /// Noise of standard deviation `sigma` (N, finite, >= 0) per axis, seeded.
    pub fn new(sigma: f64, seed: u64) -> Result<Self, DynError> {
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err(DynError::InvalidArgument {
                name: "sigma",
                value: sigma,
                reason: "must be finite and >= 0",
            });
        }
        Ok(Self {
            sigma,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15),
        })
    }

    /// Draw the next sample (N).
    #[inline]
    pub fn sample(&mut self) -> Vector3<f64> {
        let mut f = Vector3::zeros();
        for v in f.iter_mut() {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            *v = self.sigma * n;
        }
        f
    }
}

/// The disturbance the plant feels: a profile plus optional additive noise.
#[derive(Debug, Clone)]
pub struct Disturbance {
    /// Deterministic part.
    pub profile: WindProfile,
    /// Additive Gaussian force noise, if any.
    pub noise: Option<ForceNoise>,
}

impl Default for Disturbance {
    fn default() -> Self {
        Self::none()
    }
}

impl Disturbance {
    /// No disturbance.
    pub fn none() -> Self {
        Self {
            profile: WindProfile::None,
            noise: None,
        }
    }

    /// The report's sine gust (eq. 5.15), scenario S1's default.
    pub fn report_gust() -> Self {
        Self {
            profile: WindProfile::report_gust(),
            noise: None,
        }
    }

    /// A deterministic profile without noise.
    pub fn from_profile(profile: WindProfile) -> Self {
        Self {
            profile,
            noise: None,
        }
    }

    /// Add Gaussian force noise of `sigma` (N per axis).
    pub fn with_noise(mut self, sigma: f64, seed: u64) -> Result<Self, DynError> {
        self.noise = Some(ForceNoise::new(sigma, seed)?);
        Ok(self)
    }

    /// Force for the plant step starting at `t` (s). Draws one noise sample per call:
    /// call it exactly once per plant step.
    #[inline]
    pub fn step_force(&mut self, t: f64) -> Vector3<f64> {
        let mut f = self.profile.force(t);
        if let Some(n) = self.noise.as_mut() {
            f += n.sample();
        }
        f
    }

    /// Deterministic part only at time `t` (s), no noise drawn.
    #[inline]
    pub fn mean_force(&self, t: f64) -> Vector3<f64> {
        self.profile.force(t)
    }
}
