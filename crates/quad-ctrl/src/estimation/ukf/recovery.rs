//! The Cholesky factor of `P` with the documented recovery (module documentation of
//! [`super`]: jitter, then the fallback covariance).

use nalgebra::SMatrix;

/// Jitter levels (relative to `trace(P) / N`) tried before a reset.
const JITTERS: [f64; 6] = [1e-12, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2];

/// Outcome of factoring `P`.
pub(super) struct Factor<const N: usize> {
    /// Cholesky factor `L`, `P_used = L L^T`.
    pub(super) l: SMatrix<f64, N, N>,
    /// The covariance actually factored (repaired if needed).
    pub(super) p: SMatrix<f64, N, N>,
    /// Whether a repair was needed, and whether it was a reset.
    pub(super) recovered: bool,
    pub(super) reset: bool,
}

/// Cholesky factor of `p` with the documented recovery (jitter, then `fallback`).
pub(super) fn factor_with_recovery<const N: usize>(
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
