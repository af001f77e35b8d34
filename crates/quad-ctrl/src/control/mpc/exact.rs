//! Independent check of a QP solution: the exact optimum of the equality-constrained QP
//! on a given active set, by a dense KKT solve, and its KKT certificate.
//!
//! Analysis code (allocates, dense); never on the control path. The dynamics rows are
//! eliminated first (each predicted state is an affine function of the inputs and slacks,
//! read off the equality rows of `A`), which leaves a dense KKT system of size
//! `(4 + slack) N + active rows` instead of the full `n + m_eq + active`.

use super::{QpData, QpSolution};
use crate::error::CtrlError;
use nalgebra::{DMatrix, DVector};
use quad_dyn::{NU, NX};

/// The exact solution on an active set and its certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactSolution {
    /// Primal solution (QP variable layout).
    pub z: Vec<f64>,
    /// Active inequality rows used (indices into the rows of `A`).
    pub active: Vec<usize>,
    /// Multipliers of the active rows (same order), `>= 0` at the optimum.
    pub multipliers: Vec<f64>,
    /// Most negative active multiplier (0 if none negative).
    pub min_multiplier: f64,
    /// Largest violation `A_i z - b_i` over the inactive inequality rows (0 if none).
    pub max_violation: f64,
}

impl ExactSolution {
    /// True when the KKT conditions hold within `tol` (multipliers in cost units per
    /// constraint unit, violation in constraint units), i.e. the active set is optimal.
    pub fn certified(&self, tol: f64) -> bool {
        self.min_multiplier >= -tol && self.max_violation <= tol
    }
}

/// Inequality rows that Clarabel's solution treats as active: `z_i > s_i`.
pub fn active_set(sol: &QpSolution<'_>, n_eq: usize) -> Vec<usize> {
    (n_eq..sol.s.len())
        .filter(|&i| sol.z[i] > sol.s[i])
        .collect()
}

/// Solve `min 1/2 z^T P z + q^T z` s.t. the equality rows and the rows in `active` of
/// `A z = b` exactly (dense LU of the reduced KKT system).
pub fn solve_on_active_set(qp: &QpData<'_>, active: &[usize]) -> Result<ExactSolution, CtrlError> {
    let l = qp.layout;
    let n = l.n;
    let m = qp.b.len();
    // Free variables: inputs and slacks. States follow from the dynamics rows.
    let mut free = Vec::new();
    for k in 0..l.horizon {
        for i in 0..NU {
            free.push(l.u(k) + i);
        }
        for j in 0..l.rows.soft_count() {
            free.push(l.slack(k + 1, j));
        }
    }
    let nf = free.len();
    // Row-wise copy of A (dense is small enough here: m x n).
    let mut a = DMatrix::<f64>::zeros(m, n);
    for j in 0..n {
        for idx in qp.a.colptr[j]..qp.a.colptr[j + 1] {
            a[(qp.a.rowval[idx], j)] += qp.a.nzval[idx];
        }
    }
    // z = T w + z0.
    let mut t = DMatrix::<f64>::zeros(n, nf);
    let mut z0 = DVector::<f64>::zeros(n);
    for (c, &j) in free.iter().enumerate() {
        t[(j, c)] = 1.0;
    }
    for k in 1..=l.horizon {
        let xk = l.x(k);
        for i in 0..NX {
            let row = NX * (k - 1) + i;
            let diag = a[(row, xk + i)];
            if diag == 0.0 {
                return Err(CtrlError::Numerical {
                    what: "exact QP check",
                    reason: "dynamics row without its state",
                });
            }
            let mut trow = nalgebra::RowDVector::<f64>::zeros(nf);
            let mut v0 = qp.b[row];
            for c in 0..n {
                let aij = a[(row, c)];
                if c == xk + i || aij == 0.0 {
                    continue;
                }
                trow -= t.row(c) * aij;
                v0 -= aij * z0[c];
            }
            t.set_row(xk + i, &(trow / diag));
            z0[xk + i] = v0 / diag;
        }
    }
    // P T (P given as an upper triangle).
    let mut pt = DMatrix::<f64>::zeros(n, nf);
    let mut pz0 = DVector::<f64>::zeros(n);
    for j in 0..n {
        for idx in qp.p.colptr[j]..qp.p.colptr[j + 1] {
            let i = qp.p.rowval[idx];
            let v = qp.p.nzval[idx];
            let rj = t.row(j).clone_owned();
            let mut ri = pt.row_mut(i);
            ri += rj * v;
            pz0[i] += v * z0[j];
            if i != j {
                let rti = t.row(i).clone_owned();
                let mut rj_mut = pt.row_mut(j);
                rj_mut += rti * v;
                pz0[j] += v * z0[i];
            }
        }
    }
    let q = DVector::from_column_slice(qp.q);
    let h = t.transpose() * &pt;
    let g = t.transpose() * (pz0 + &q);
    let na = active.len();
    let mut kkt = DMatrix::<f64>::zeros(nf + na, nf + na);
    kkt.view_mut((0, 0), (nf, nf))
        .copy_from(&((&h + h.transpose()) * 0.5));
    let mut rhs = DVector::<f64>::zeros(nf + na);
    rhs.rows_mut(0, nf).copy_from(&(-&g));
    for (r, &row) in active.iter().enumerate() {
        let arow = a.row(row);
        let c = arow * &t;
        kkt.view_mut((nf + r, 0), (1, nf)).copy_from(&c);
        kkt.view_mut((0, nf + r), (nf, 1)).copy_from(&c.transpose());
        rhs[nf + r] = qp.b[row] - (arow * &z0)[0];
    }
    let sol = kkt.lu().solve(&rhs).ok_or(CtrlError::Numerical {
        what: "exact QP check",
        reason: "singular KKT system on this active set",
    })?;
    let w = sol.rows(0, nf).into_owned();
    let z = &t * w + z0;
    let multipliers: Vec<f64> = sol.rows(nf, na).iter().copied().collect();
    let min_multiplier = multipliers.iter().fold(0.0_f64, |acc, v| acc.min(*v));
    let az = &a * &z;
    let mut max_violation: f64 = 0.0;
    for row in qp.n_eq..m {
        if !active.contains(&row) {
            max_violation = max_violation.max(az[row] - qp.b[row]);
        }
    }
    Ok(ExactSolution {
        z: z.iter().copied().collect(),
        active: active.to_vec(),
        multipliers,
        min_multiplier,
        max_violation,
    })
}
