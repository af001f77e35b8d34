//! Sigma points and weights (eq. 6.3-6.4): [`SigmaPoints`], [`Weights`], a set of
//! points ([`SigmaSet`]) and the unscented transform of a function.

use crate::error::CtrlError;
use nalgebra::{SMatrix, SVector};

/// How sigma points and weights are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SigmaPoints {
    /// The report's eq. 6.3-6.4: spread `sqrt(N + kappa)`, centre weight
    /// `kappa / (N + kappa)`. Needs `N + kappa > 0`; `kappa >= 0` keeps every weight
    /// non-negative (so the sampled covariance is positive semidefinite).
    Kappa {
        /// `kappa` (-).
        kappa: f64,
    },
    /// The scaled unscented transform: `lambda = alpha^2 (N + kappa) - N`.
    /// Needs `alpha > 0`, `N + lambda > 0`; `beta = 2` is optimal for Gaussians.
    Scaled {
        /// Spread `alpha` (-), usually in `(0, 1]`.
        alpha: f64,
        /// Prior-knowledge term `beta` (-), added to the centre covariance weight.
        beta: f64,
        /// Secondary scaling `kappa` (-), usually 0 or `3 - N`.
        kappa: f64,
    },
}

impl Default for SigmaPoints {
    /// The report's form with `kappa = 1`: all weights positive.
    fn default() -> Self {
        Self::Kappa { kappa: 1.0 }
    }
}

/// Sigma-point spread and weights for a state of size `n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// Spread `c`: points at `mu +- c L e_i` (-).
    pub spread: f64,
    /// Mean weight of the centre point.
    pub mean0: f64,
    /// Covariance weight of the centre point.
    pub cov0: f64,
    /// Weight of every other point (mean and covariance).
    pub other: f64,
}

impl SigmaPoints {
    /// Spread and weights for state size `n`, or an error if the parameters are invalid.
    pub fn weights(&self, n: usize) -> Result<Weights, CtrlError> {
        let nf = n as f64;
        let bad = |name, reason| Err(CtrlError::InvalidSetting { name, reason });
        if n == 0 {
            return bad("state size", "must be > 0");
        }
        match *self {
            Self::Kappa { kappa } => {
                if !(kappa.is_finite() && nf + kappa > 0.0) {
                    return bad("kappa", "must be finite with N + kappa > 0");
                }
                let w0 = kappa / (nf + kappa);
                Ok(Weights {
                    spread: (nf + kappa).sqrt(),
                    mean0: w0,
                    cov0: w0,
                    other: 0.5 / (nf + kappa),
                })
            }
            Self::Scaled { alpha, beta, kappa } => {
                if !(alpha.is_finite() && alpha > 0.0) {
                    return bad("alpha", "must be finite and > 0");
                }
                if !beta.is_finite() {
                    return bad("beta", "must be finite");
                }
                if !kappa.is_finite() {
                    return bad("kappa", "must be finite");
                }
                let lambda = alpha * alpha * (nf + kappa) - nf;
                if !(nf + lambda > 0.0 && (nf + lambda).is_finite()) {
                    return bad("kappa", "must give N + lambda = alpha^2 (N + kappa) > 0");
                }
                let wm0 = lambda / (nf + lambda);
                Ok(Weights {
                    spread: (nf + lambda).sqrt(),
                    mean0: wm0,
                    cov0: wm0 + 1.0 - alpha * alpha + beta,
                    other: 0.5 / (nf + lambda),
                })
            }
        }
    }
}

/// `2N + 1` points (or their images of size `K`): centre, plus and minus branches,
/// one point per column of `plus` and `minus`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaSet<const N: usize, const K: usize> {
    /// Centre point (or its image).
    pub center: SVector<f64, K>,
    /// Column `i`: the point `mu + c S e_i` (or its image).
    pub plus: SMatrix<f64, K, N>,
    /// Column `i`: the point `mu - c S e_i` (or its image).
    pub minus: SMatrix<f64, K, N>,
}

impl<const N: usize, const K: usize> SigmaSet<N, K> {
    /// All points zero.
    pub fn zeros() -> Self {
        Self {
            center: SVector::zeros(),
            plus: SMatrix::zeros(),
            minus: SMatrix::zeros(),
        }
    }

    pub(super) fn all_finite(&self) -> bool {
        self.center.iter().all(|x| x.is_finite())
            && self.plus.iter().all(|x| x.is_finite())
            && self.minus.iter().all(|x| x.is_finite())
    }

    /// Weighted mean.
    pub fn mean(&self, w: &Weights) -> SVector<f64, K> {
        let mut s = self.center * w.mean0;
        for i in 0..N {
            s += (self.plus.column(i) + self.minus.column(i)) * w.other;
        }
        s
    }

    /// Deviations of the branches from `mean`.
    fn deviations(&self, mean: &SVector<f64, K>) -> (SMatrix<f64, K, N>, SMatrix<f64, K, N>) {
        let mut dp = self.plus;
        let mut dm = self.minus;
        for i in 0..N {
            let mut c = dp.column_mut(i);
            c -= mean;
            let mut c = dm.column_mut(i);
            c -= mean;
        }
        (dp, dm)
    }

    /// Weighted covariance about `mean`.
    pub fn covariance(&self, w: &Weights, mean: &SVector<f64, K>) -> SMatrix<f64, K, K> {
        let (dp, dm) = self.deviations(mean);
        let d0 = self.center - mean;
        let mut c = (dp * dp.transpose() + dm * dm.transpose()) * w.other;
        c.ger(w.cov0, &d0, &d0, 1.0);
        c
    }
}

/// Generate the sigma points of `(mu, S S^T)` with spread `c`, for any square root
/// `S` of the covariance (the Cholesky factor, or a row-permuted one).
pub fn sigma_points<const N: usize>(
    mu: &SVector<f64, N>,
    l: &SMatrix<f64, N, N>,
    spread: f64,
) -> SigmaSet<N, N> {
    let mut s = SigmaSet::<N, N>::zeros();
    s.center = *mu;
    for i in 0..N {
        let d = l.column(i) * spread;
        s.plus.set_column(i, &(mu + d));
        s.minus.set_column(i, &(mu - d));
    }
    s
}

/// Moments of `y = f(x)` from [`unscented_transform`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transformed<const N: usize, const K: usize> {
    /// Mean of `y`.
    pub mean: SVector<f64, K>,
    /// Covariance of `y`.
    pub cov: SMatrix<f64, K, K>,
    /// Cross-covariance `Cov(x, y)`.
    pub cross: SMatrix<f64, N, K>,
}

/// The unscented transform of `(mu, P)` through `f`: mean, covariance, and the
/// cross-covariance `Cov(x, f(x))`. Allocation-free; fails only if `P` is not
/// positive definite or the sigma-point parameters are invalid.
pub fn unscented_transform<const N: usize, const K: usize>(
    mu: &SVector<f64, N>,
    p: &SMatrix<f64, N, N>,
    sigma: &SigmaPoints,
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, K>,
) -> Result<Transformed<N, K>, CtrlError> {
    let w = sigma.weights(N)?;
    let l = p
        .cholesky()
        .ok_or(CtrlError::Numerical {
            what: "unscented transform",
            reason: "covariance not positive definite",
        })?
        .unpack();
    let xs = sigma_points(mu, &l, w.spread);
    let ys = map_set(&xs, |x| f(x));
    let ym = ys.mean(&w);
    let pyy = ys.covariance(&w, &ym);
    let pxy = cross_covariance(&l, &ys, &w);
    Ok(Transformed {
        mean: ym,
        cov: pyy,
        cross: pxy,
    })
}

/// Map every point of a set through `f`.
pub fn map_set<const N: usize, const K: usize>(
    xs: &SigmaSet<N, N>,
    mut f: impl FnMut(&SVector<f64, N>) -> SVector<f64, K>,
) -> SigmaSet<N, K> {
    let mut ys = SigmaSet::<N, K>::zeros();
    ys.center = f(&xs.center);
    for i in 0..N {
        ys.plus.set_column(i, &f(&xs.plus.column(i).into_owned()));
        ys.minus.set_column(i, &f(&xs.minus.column(i).into_owned()));
    }
    ys
}

/// `Cov(x, y)` of points `mu +- c S e_i` and their images `ys`. The centre has zero
/// deviation and the branch deviations are `+-c S e_i`, so
/// `T = W_i sum_i c S e_i (Y+_i - Y-_i)^T = c W_i S (Y+ - Y-)^T` (the image mean cancels).
pub(super) fn cross_covariance<const N: usize, const K: usize>(
    l: &SMatrix<f64, N, N>,
    ys: &SigmaSet<N, K>,
    w: &Weights,
) -> SMatrix<f64, N, K> {
    l * (ys.plus - ys.minus).transpose() * (w.spread * w.other)
}
