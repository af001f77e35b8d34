//! A generic, allocation-free unscented Kalman filter (report ch. 6.2.1).
//!
//! The filter is generic over the state size `N` (const generic of [`Ukf`]) and
//! over the measurement size `M` (const generic of [`Ukf::update`]), so one filter
//! can fuse several sensors of different sizes at different rates. Everything lives
//! in nalgebra static storage; [`Ukf::predict`] and [`Ukf::update`] never touch the
//! heap.
//!
//! # Sigma points (eq. 6.3-6.4)
//! Stable Rust cannot name `SMatrix<f64, N, {2N+1}>` for a generic `N`, so the
//! `2N + 1` sigma points are stored as a centre plus two `N x N` matrices, one point
//! per column ([`SigmaSet`]):
//! ```text
//! X_0    = mu
//! X_+i   = mu + c L e_i,    X_-i = mu - c L e_i,    i = 1..N,    P = L L^T
//! ```
//! with spread `c` and weights set by [`SigmaPoints`]:
//! * [`SigmaPoints::Kappa`], the report's form (Julier & Uhlmann): `c = sqrt(N + kappa)`,
//!   `W_0 = kappa / (N + kappa)`, `W_i = 1 / (2 (N + kappa))`, the same weights for
//!   the mean and the covariance.
//! * [`SigmaPoints::Scaled`] (Julier 2002, Wan & van der Merwe 2000):
//!   `lambda = alpha^2 (N + kappa) - N`, `c = sqrt(N + lambda)`,
//!   `Wm_0 = lambda / (N + lambda)`, `Wc_0 = Wm_0 + 1 - alpha^2 + beta`,
//!   `W_i = 1 / (2 (N + lambda))`.
//!
//! # Steps
//! * predict (eq. 6.6-6.8): sample from `(x, P)`, propagate each point through the
//!   [`ProcessModel`], weighted mean and covariance, plus the additive process
//!   noise `Q` (per step).
//! * update (eq. 6.9-6.15): re-sample from the prediction, map each point through
//!   the [`MeasurementModel`], `S = Var(h) + R`, `T = Cov(X, h)`, `K = T S^-1`
//!   through the Cholesky factor `S = Ls Ls^T` (no explicit inverse):
//!   `G = Ls^-1 T^T`, `x += G^T Ls^-1 (y - y_hat)`, `P -= G^T G` (that is
//!   `K T^T = K S K^T` of eq. 6.15, symmetric by construction), then explicit
//!   symmetrization `P = (P + P^T) / 2` after every predict and update.
//!   A model that declares itself linear ([`MeasurementModel::linear_map`]) gets the
//!   same update from the closed-form moments, without sigma points.
//!
//! # Square root and factor order
//! The points lie along the columns of a square root `S` of `P` (`S S^T = P`): by
//! default the lower Cholesky factor. [`Ukf::with_factor_order`] factors `P` with
//! its variables taken in another order (then `S` is a row-permuted triangular
//! factor). Any square root gives the same first two moments; the order decides
//! which points differ from the centre in which variables, which a
//! [`ProcessModel::propagate_set`] can exploit (the wind UKF does).
//!
//! # Covariance recovery
//! Sampling needs the Cholesky factor of `P`. When `P` is not numerically positive
//! definite (round-off, negative weights, a bad model), the filter
//! 1. symmetrizes `P`,
//! 2. adds a diagonal jitter `eps * s` with `s = max(trace(P) / N, 1e-300)` and
//!    `eps = 1e-12, 1e-10, ..., 1e-2` (6 attempts, each from the symmetrized `P`),
//! 3. and if none factors, or `P` holds non-finite entries, resets `P` to the
//!    fallback covariance (the initial covariance given to [`Ukf::new`], or the
//!    one given to [`Ukf::reset`]).
//!
//! Each repaired factorization counts once in [`Ukf::recoveries`]; resets are also
//! counted in [`Ukf::resets`]. A repair is not an error: the step then proceeds
//! with the repaired `P`.
//!
//! # Errors
//! Non-finite inputs or measurements (and non-finite outputs of a user's
//! measurement model) give [`CtrlError::NonFiniteObservation`]; a bad `dt` gives
//! [`CtrlError::InvalidSetting`]; a non-finite propagated sigma point, an innovation
//! covariance that is not positive definite (possible only with negative weights)
//! or a non-finite result gives [`CtrlError::Numerical`]. In every error case the filter state
//! (mean, covariance, counters) is left exactly as it was.

use crate::error::CtrlError;
use nalgebra::{SMatrix, SVector};

/// A process model `x_{k+1} = f(x_k, u_k, dt)` (eq. 6.1, without the noise).
pub trait ProcessModel<const N: usize> {
    /// The input held over the step (rotor thrusts, a control vector, `()` ...).
    type Input;

    /// Propagate state `x` over `dt` seconds with input `u` held.
    fn propagate(&self, x: &SVector<f64, N>, u: &Self::Input, dt: f64) -> SVector<f64, N>;

    /// Whether `u` is usable (default: always). Non-finite inputs are rejected by the
    /// filter before anything is computed when this returns `false`; in any case a
    /// non-finite propagated point is rejected after.
    fn input_is_finite(&self, _u: &Self::Input) -> bool {
        true
    }

    /// Propagate a whole sigma-point set (default: [`ProcessModel::propagate`] on
    /// every point). Override to exploit structure, e.g. points that differ from the
    /// centre only in directions where the model is linear; the result must equal
    /// the default to rounding.
    fn propagate_set(&self, xs: &SigmaSet<N, N>, u: &Self::Input, dt: f64) -> SigmaSet<N, N> {
        map_set(xs, |x| self.propagate(x, u, dt))
    }
}

/// A measurement model `y = h(x)` (eq. 6.2, without the noise).
pub trait MeasurementModel<const N: usize, const M: usize> {
    /// Predicted measurement of state `x`.
    fn measure(&self, x: &SVector<f64, N>) -> SVector<f64, M>;

    /// `Some(H)` if the model is exactly linear, `h(x) = H x` (default `None`). For a
    /// linear model the unscented update equals the Kalman update
    /// (`y_hat = H x`, `S = H P H^T + R`, `T = P H^T`), so the filter then skips the
    /// sigma points; the result is the same to rounding (tested), only cheaper.
    fn linear_map(&self) -> Option<SMatrix<f64, M, N>> {
        None
    }
}

/// A validated covariance: finite, symmetric (to 1e-9 relative) and positive definite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance<const K: usize>(SMatrix<f64, K, K>);

impl<const K: usize> Covariance<K> {
    /// Check and wrap `m` (exactly symmetrized after the check).
    pub fn new(m: SMatrix<f64, K, K>) -> Result<Self, CtrlError> {
        let bad = |reason| CtrlError::InvalidSetting {
            name: "covariance",
            reason,
        };
        if !m.iter().all(|v| v.is_finite()) {
            return Err(bad("must be finite"));
        }
        let scale = m.amax().max(f64::MIN_POSITIVE);
        if (m - m.transpose()).amax() > 1e-9 * scale {
            return Err(bad("must be symmetric"));
        }
        let sym = (m + m.transpose()) * 0.5;
        if sym.cholesky().is_none() {
            return Err(bad("must be positive definite"));
        }
        Ok(Self(sym))
    }

    /// Diagonal covariance from standard deviations (each finite and > 0).
    pub fn from_sigmas(sigmas: &SVector<f64, K>) -> Result<Self, CtrlError> {
        if !sigmas.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "covariance",
                reason: "every standard deviation must be finite and > 0",
            });
        }
        Self::new(SMatrix::from_diagonal(&sigmas.component_mul(sigmas)))
    }

    /// The matrix.
    #[inline]
    pub fn matrix(&self) -> &SMatrix<f64, K, K> {
        &self.0
    }

    /// `k * self`, for a finite `k > 0`.
    pub fn scaled(&self, k: f64) -> Result<Self, CtrlError> {
        if !(k.is_finite() && k > 0.0) {
            return Err(CtrlError::InvalidSetting {
                name: "covariance scale",
                reason: "must be finite and > 0",
            });
        }
        Ok(Self(self.0 * k))
    }
}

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

    fn all_finite(&self) -> bool {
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
fn cross_covariance<const N: usize, const K: usize>(
    l: &SMatrix<f64, N, N>,
    ys: &SigmaSet<N, K>,
    w: &Weights,
) -> SMatrix<f64, N, K> {
    l * (ys.plus - ys.minus).transpose() * (w.spread * w.other)
}

/// Jitter levels (relative to `trace(P) / N`) tried before a reset.
const JITTERS: [f64; 6] = [1e-12, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2];

/// Outcome of factoring `P`.
struct Factor<const N: usize> {
    /// Cholesky factor `L`, `P_used = L L^T`.
    l: SMatrix<f64, N, N>,
    /// The covariance actually factored (repaired if needed).
    p: SMatrix<f64, N, N>,
    /// Whether a repair was needed, and whether it was a reset.
    recovered: bool,
    reset: bool,
}

/// Cholesky factor of `p` with the documented recovery (jitter, then `fallback`).
fn factor_with_recovery<const N: usize>(
    p: &SMatrix<f64, N, N>,
    fallback: &SMatrix<f64, N, N>,
) -> Factor<N> {
    if let Some(c) = p.cholesky() {
        return Factor {
            l: c.unpack(),
            p: *p,
            recovered: false,
            reset: false,
        };
    }
    if p.iter().all(|v| v.is_finite()) {
        let sym = (p + p.transpose()) * 0.5;
        let scale = (sym.trace() / N as f64).abs().max(1e-300);
        for eps in JITTERS {
            let mut pj = sym;
            for i in 0..N {
                pj[(i, i)] += eps * scale;
            }
            if let Some(c) = pj.cholesky() {
                return Factor {
                    l: c.unpack(),
                    p: pj,
                    recovered: true,
                    reset: false,
                };
            }
        }
    }
    // The fallback is validated positive definite at construction.
    let l = fallback
        .cholesky()
        .map(|c| c.unpack())
        .unwrap_or_else(SMatrix::identity);
    Factor {
        l,
        p: *fallback,
        recovered: true,
        reset: true,
    }
}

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
