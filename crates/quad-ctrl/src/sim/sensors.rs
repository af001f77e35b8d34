//! Noisy state measurements at the control rate.

use crate::estimation::SensorNoise;
use quad_dyn::State;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// Adds independent zero-mean Gaussian noise to every state component.
#[derive(Debug, Clone)]
pub struct Sensors {
    sigmas: State,
    rng: ChaCha8Rng,
}

impl Sensors {
    /// Sensors with the given noise levels, seeded (deterministic per seed).
    pub fn new(noise: &SensorNoise, seed: u64) -> Self {
        Self {
            sigmas: noise.sigmas(),
            rng: ChaCha8Rng::seed_from_u64(seed.wrapping_mul(0xA24B_AED4_963E_E407) ^ 0x5EED),
        }
    }

    /// Measure the true state `x`. Allocation-free.
    #[inline]
    pub fn measure(&mut self, x: &State) -> State {
        let mut y = *x;
        for i in 0..y.len() {
            let n: f64 = StandardNormal.sample(&mut self.rng);
            y[i] += self.sigmas[i] * n;
        }
        y
    }
}
