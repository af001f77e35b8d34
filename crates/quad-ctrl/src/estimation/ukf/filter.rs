//! The filter: [`Ukf`], its state and counters, the predict (eq. 6.6-6.8) and update
//! (eq. 6.9-6.15) steps.

use super::covariance::Covariance;
use super::model::{MeasurementModel, ProcessModel};
use super::recovery::{factor_with_recovery, Factor};
use super::sigma::{cross_covariance, map_set, sigma_points, SigmaPoints, Weights};
use crate::error::CtrlError;
use nalgebra::{SMatrix, SVector};

/// The unscented Kalman filter over a state of size `N`.
///
/// Holds the mean, the covariance, the fallback covariance and the weights.
/// The process and measurement models, `Q` and `R` are passed to each step, so
/// one filter can use several sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct Ukf<const N: usize> {
    x: SVector<f64, N>,
    p: SMatrix<f64, N, N>,
    fallback: Covariance<N>,
    sigma: SigmaPoints,
    weights: Weights,
    order: Option<[usize; N]>,
    recoveries: u64,
    resets: u64,
}

impl<const N: usize> Ukf<N> {
    /// A filter at mean `x0` with covariance `p0` (also the fallback covariance of
    /// the recovery). Fails on a non-finite `x0` or invalid sigma-point parameters.
    pub fn new(
        x0: SVector<f64, N>,
        p0: Covariance<N>,
        sigma: SigmaPoints,
    ) -> Result<Self, CtrlError> {
        let weights = sigma.weights(N)?;
        if !x0.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::InvalidSetting {
                name: "x0",
                reason: "must be finite",
            });
        }
        Ok(Self {
            x: x0,
            p: *p0.matrix(),
            fallback: p0,
            sigma,
            weights,
            order: None,
            recoveries: 0,
            resets: 0,
        })
    }

    /// Factor `P` with its variables in the order `order` (a permutation of
    /// `0..N`): `S[order[i], j] = L[i, j]` with `L L^T = P[order, order]`. Column `j`
    /// of `S` is then zero in the variables `order[0..j]`.
    pub fn with_factor_order(mut self, order: [usize; N]) -> Result<Self, CtrlError> {
        let mut seen = [false; N];
        for &i in &order {
            if i >= N || seen[i] {
                return Err(CtrlError::InvalidSetting {
                    name: "factor order",
                    reason: "must be a permutation of 0..N",
                });
            }
            seen[i] = true;
        }
        self.order = Some(order);
        Ok(self)
    }

    /// Restart at `x0` with covariance `p0`, which becomes the new fallback; the
    /// counters are cleared.
    pub fn reset(&mut self, x0: SVector<f64, N>, p0: Covariance<N>) -> Result<(), CtrlError> {
        let order = self.order;
        *self = Self::new(x0, p0, self.sigma)?;
        self.order = order;
        Ok(())
    }

    /// Current mean.
    #[inline]
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }

    /// Current covariance (symmetric).
    #[inline]
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// Sigma-point settings.
    #[inline]
    pub fn sigma_points(&self) -> &SigmaPoints {
        &self.sigma
    }

    /// Spread and weights in use.
    #[inline]
    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// Number of factorizations that needed a repair (jitter or reset) since construction.
    #[inline]
    pub fn recoveries(&self) -> u64 {
        self.recoveries
    }

    /// Number of those repairs that reset the covariance to the fallback.
    #[inline]
    pub fn resets(&self) -> u64 {
        self.resets
    }

    /// Overwrite the mean (e.g. to re-initialize one block). Must be finite.
    pub fn set_state(&mut self, x: SVector<f64, N>) -> Result<(), CtrlError> {
        if !x.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::NonFiniteObservation { what: "state" });
        }
        self.x = x;
        Ok(())
    }

    /// Overwrite the covariance. It is not checked for definiteness: a bad one goes
    /// through the recovery at the next step (this is how tests exercise it).
    pub fn set_covariance_unchecked(&mut self, p: SMatrix<f64, N, N>) {
        self.p = p;
    }

    /// Factor `P` (in the configured order) with the documented recovery.
    fn factor(&self) -> Factor<N> {
        match &self.order {
            None => factor_with_recovery(&self.p, self.fallback.matrix()),
            Some(o) => {
                let perm =
                    |m: &SMatrix<f64, N, N>| SMatrix::<f64, N, N>::from_fn(|i, j| m[(o[i], o[j])]);
                let f = factor_with_recovery(&perm(&self.p), &perm(self.fallback.matrix()));
                let mut l = SMatrix::<f64, N, N>::zeros();
                let mut p = SMatrix::<f64, N, N>::zeros();
                for i in 0..N {
                    for j in 0..N {
                        l[(o[i], j)] = f.l[(i, j)];
                        p[(o[i], o[j])] = f.p[(i, j)];
                    }
                }
                Factor { l, p, ..f }
            }
        }
    }

    fn count(&mut self, f: &Factor<N>) {
        if f.recovered {
            self.recoveries += 1;
        }
        if f.reset {
            self.resets += 1;
        }
    }

    /// Time update (eq. 6.6-6.8): propagate the sigma points through `model` over `dt`
    /// seconds with input `u` held, then add the per-step process noise `q`.
    ///
    /// Errors (state unchanged): `dt` not finite and > 0 ([`CtrlError::InvalidSetting`]),
    /// `u` rejected by [`ProcessModel::input_is_finite`]
    /// ([`CtrlError::NonFiniteObservation`]), or a non-finite propagated point
    /// ([`CtrlError::Numerical`]; e.g. a covariance grown so large, after many predicts
    /// without an update, that sigma points reach a singularity of the model).
    pub fn predict<F: ProcessModel<N>>(
        &mut self,
        model: &F,
        u: &F::Input,
        dt: f64,
        q: &Covariance<N>,
    ) -> Result<(), CtrlError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "dt",
                reason: "must be finite and > 0",
            });
        }
        if !model.input_is_finite(u) {
            return Err(CtrlError::NonFiniteObservation { what: "input" });
        }
        let f = self.factor();
        let xs = sigma_points(&self.x, &f.l, self.weights.spread);
        let ys = model.propagate_set(&xs, u, dt);
        if !ys.all_finite() {
            return Err(CtrlError::Numerical {
                what: "UKF predict",
                reason: "non-finite propagated sigma point",
            });
        }
        let xm = ys.mean(&self.weights);
        let mut p = ys.covariance(&self.weights, &xm) + q.matrix();
        symmetrize(&mut p);
        if !p.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::Numerical {
                what: "UKF predict",
                reason: "non-finite covariance",
            });
        }
        self.count(&f);
        self.x = xm;
        self.p = p;
        Ok(())
    }

    /// Measurement update (eq. 6.9-6.15) with measurement `y` of model `h` and
    /// noise covariance `r`. Returns the normalized innovation squared
    /// `nu^T S^-1 nu` (chi-square with `M` degrees of freedom when consistent).
    ///
    /// Errors (state unchanged): non-finite `y`, non-finite predicted measurement,
    /// or an innovation covariance that is not positive definite.
    pub fn update<const M: usize, H: MeasurementModel<N, M>>(
        &mut self,
        h: &H,
        y: &SVector<f64, M>,
        r: &Covariance<M>,
    ) -> Result<f64, CtrlError> {
        if !y.iter().all(|v| v.is_finite()) {
            return Err(CtrlError::NonFiniteObservation {
                what: "measurement",
            });
        }
        let (ym, mut s, t, f) = if let Some(hm) = h.linear_map() {
            // Linear model: the moments in closed form (what the sigma points give).
            let pht = self.p * hm.transpose();
            (hm * self.x, hm * pht + r.matrix(), pht, None)
        } else {
            let f = self.factor();
            let xs = sigma_points(&self.x, &f.l, self.weights.spread);
            let ys = map_set(&xs, |x| h.measure(x));
            if !ys.all_finite() {
                return Err(CtrlError::NonFiniteObservation {
                    what: "measurement",
                });
            }
            let w = &self.weights;
            let ym = ys.mean(w);
            let s = ys.covariance(w, &ym) + r.matrix();
            let t = cross_covariance(&f.l, &ys, w);
            (ym, s, t, Some(f))
        };
        if !(ym.iter().all(|v| v.is_finite()) && s.iter().all(|v| v.is_finite())) {
            return Err(CtrlError::Numerical {
                what: "UKF update",
                reason: "non-finite predicted measurement or innovation covariance",
            });
        }
        symmetrize(&mut s);
        let chol = s.cholesky().ok_or(CtrlError::Numerical {
            what: "UKF update",
            reason: "innovation covariance not positive definite",
        })?;
        // With S = Ls Ls^T and G = Ls^-1 T^T (one triangular solve, no inverse):
        // K = T S^-1 = G^T Ls^-1, so K nu = G^T (Ls^-1 nu) and
        // K T^T = K S K^T = G^T G (eq. 6.15), symmetric positive semidefinite.
        let ls = chol.l_dirty();
        let g: SMatrix<f64, M, N> = ls.solve_lower_triangular_unchecked(&t.transpose());
        let nu = y - ym;
        let z = ls.solve_lower_triangular_unchecked(&nu);
        let x = self.x + g.transpose() * z;
        let p_prior = f.as_ref().map_or(&self.p, |f| &f.p);
        let mut p = p_prior - g.transpose() * g;
        symmetrize(&mut p);
        let nis = z.norm_squared();
        if !(x.iter().all(|v| v.is_finite()) && p.iter().all(|v| v.is_finite())) {
            return Err(CtrlError::Numerical {
                what: "UKF update",
                reason: "non-finite result",
            });
        }
        if let Some(f) = &f {
            self.count(f);
        }
        self.x = x;
        self.p = p;
        Ok(nis)
    }
}

#[inline]
fn symmetrize<const K: usize>(m: &mut SMatrix<f64, K, K>) {
    for i in 0..K {
        for j in (i + 1)..K {
            let a = 0.5 * (m[(i, j)] + m[(j, i)]);
            m[(i, j)] = a;
            m[(j, i)] = a;
        }
    }
}
