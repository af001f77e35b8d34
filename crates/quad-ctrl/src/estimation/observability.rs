//! Observability of the wind filter's augmented model (report eq. 6.17) for each
//! measurement set, linearized at hover: rank, singular values and the unobservable
//! directions. Analysis code (dense, allocating), never on the control path.
//!
//! With the report's set (eq. 6.16) the rank is 9 of 15: position (3), yaw (1) and the
//! tilt/wind split (2) are unobservable (see [`super::wind_ukf`]); the full set gives 15.

use super::measurement::MeasurementSet;
use super::wind_ukf::{AugCov, IDX_WIND, NZ};
use nalgebra::DMatrix;
use quad_dyn::{linearize_hover, Quadrotor, NX};

/// Relative tolerance of the observability rank: singular values at most
/// `OBSERVABILITY_RTOL * sigma_max` of the (block-row normalized) observability
/// matrix count as zero. At hover the nonzero singular values are above 2e-2 of the
/// largest and the zero ones below 1e-16 of it (both sets, Table 3.1 parameters),
/// so the decision is not sensitive to the tolerance.
pub const OBSERVABILITY_RTOL: f64 = 1e-9;

/// Continuous-time Jacobian of the augmented model at hover (yaw 0): the 12-state
/// `A` of [`linearize_hover`], `d v'/d F = I/m`, and `F' = 0`.
pub fn augmented_hover_jacobian(model: &Quadrotor) -> AugCov {
    let (a, _) = linearize_hover(model, 0.0);
    let mut az = AugCov::zeros();
    az.fixed_view_mut::<NX, NX>(0, 0).copy_from(&a);
    let m = model.params().mass;
    for i in 0..3 {
        az[(3 + i, IDX_WIND + i)] = 1.0 / m;
    }
    az
}

/// Output matrix `C` (dim x 15) of a measurement set.
pub fn output_matrix(set: MeasurementSet) -> DMatrix<f64> {
    let idx = set.indices();
    let mut c = DMatrix::zeros(idx.len(), NZ);
    for (row, &i) in idx.iter().enumerate() {
        c[(row, i)] = 1.0;
    }
    c
}

/// Observability matrix `[C; C A; ...; C A^14]` of the augmented system linearized at
/// hover, each block row `C A^k` scaled to unit Frobenius norm (a rank-preserving
/// balancing: the powers of `A` span many orders of magnitude). Setup/analysis code.
pub fn observability_matrix(model: &Quadrotor, set: MeasurementSet) -> DMatrix<f64> {
    let a = DMatrix::from_column_slice(NZ, NZ, augmented_hover_jacobian(model).as_slice());
    let c = output_matrix(set);
    let m = c.nrows();
    let mut o = DMatrix::zeros(m * NZ, NZ);
    let mut block = c;
    for k in 0..NZ {
        let n = block.norm();
        let scaled = if n > 0.0 { &block / n } else { block.clone() };
        o.view_mut((k * m, 0), (m, NZ)).copy_from(&scaled);
        block = &block * &a;
    }
    o
}

/// Singular values of [`observability_matrix`], largest first.
pub fn observability_singular_values(model: &Quadrotor, set: MeasurementSet) -> Vec<f64> {
    let mut s: Vec<f64> = observability_matrix(model, set)
        .singular_values()
        .iter()
        .copied()
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// Rank of the observability matrix of the augmented system at hover (SVD, relative
/// tolerance [`OBSERVABILITY_RTOL`]). 15 means the state and the wind are observable.
pub fn observability_rank(model: &Quadrotor, set: MeasurementSet) -> usize {
    let s = observability_singular_values(model, set);
    let tol = OBSERVABILITY_RTOL * s.first().copied().unwrap_or(0.0);
    s.iter().filter(|&&v| v > tol).count()
}

/// Orthonormal basis (15 x k, one direction per column) of the unobservable subspace
/// at hover: the right singular vectors of the observability matrix whose singular
/// values are below the tolerance. Empty (15 x 0) when fully observable.
pub fn unobservable_directions(model: &Quadrotor, set: MeasurementSet) -> DMatrix<f64> {
    let o = observability_matrix(model, set);
    // O^T O is 15 x 15: its eigenvectors are the right singular vectors of O.
    let svd = o.svd(false, true);
    let vt = svd.v_t.unwrap_or_else(|| DMatrix::zeros(0, NZ));
    let smax = svd.singular_values.max();
    let tol = OBSERVABILITY_RTOL * smax;
    let cols: Vec<_> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] <= tol)
        .map(|i| vt.row(i).transpose())
        .collect();
    // Directions with no singular value at all (more columns than rows) cannot happen
    // here: O has 15 * dim >= 15 rows.
    if cols.is_empty() {
        DMatrix::zeros(NZ, 0)
    } else {
        DMatrix::from_columns(&cols)
    }
}
