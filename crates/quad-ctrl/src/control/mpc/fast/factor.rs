//! The equality-constrained solve on an active set: the Schur complement over the cached
//! operator, its factorization that skips dependent rows, and the multiplier terms.

use super::*;

impl FastMpc {
    /// Solve the equality-constrained QP on the current active set. On success `xs`, `us`
    /// hold the solution and `lambda` the multipliers.
    pub(super) fn solve_eqp(
        &mut self,
        x0: &State,
        budget: &StepBudget,
    ) -> Result<(), DeclineReason> {
        // rotor rows first: they are mutually independent, so a dependent row found by the
        // factorization below is always a state row
        let mut w = 0;
        for r in 0..self.active.len() {
            if matches!(self.active[r], Constraint::Rotor { .. }) {
                self.active.swap(w, r);
                w += 1;
            }
        }
        let m = self.active.len();
        // base solution with relaxed penalties (x0, references)
        self.reset_terms();
        self.pass(x0, false, self.horizon);
        if m == 0 {
            return Ok(());
        }
        // Schur complement S = C H^-1 C' and rhs = C z0 - d
        for j in 0..m {
            let (v, d) = self.row_value(&self.active[j], false);
            self.rhs[j] = v - d;
        }
        if self.schur_table.is_empty() {
            for j in 0..m {
                if budget.expired() {
                    return Err(DeclineReason::Deadline);
                }
                // sensitivity of a unit linear term on row j, from x0 = 0, no references
                let cj = self.active[j];
                self.sensitivity(&cj);
                for i in 0..m {
                    // dz = -H^-1 c_j, so (C H^-1 C')_{ij} = -c_i' dz
                    let (v, _) = self.row_value(&self.active[i], true);
                    self.schur[i * m + j] = -v;
                }
            }
            // symmetrize
            for i in 0..m {
                for j in 0..i {
                    let s = 0.5 * (self.schur[i * m + j] + self.schur[j * m + i]);
                    self.schur[i * m + j] = s;
                    self.schur[j * m + i] = s;
                }
            }
        } else {
            // entries from the table computed at setup (see `build_schur_table`), which
            // is exactly symmetric: the lower triangle, row by row (one table row per
            // active row, read in order), mirrored. The deadline is read every 16 rows:
            // at N = 200 the table has 2400^2 entries and m^2 reads of it are the
            // longest stretch of the step without a check otherwise (measured: up to
            // 2-3 ms of thread CPU at N = 50 with m near `max_active`).
            let nb = self.n_base();
            for i in 0..m {
                self.base[i] = self.base_row(&self.active[i]);
            }
            for i in 0..m {
                if i % 16 == 15 && budget.expired() {
                    return Err(DeclineReason::Deadline);
                }
                let (bi, si) = self.base[i];
                let row = &self.schur_table[bi * nb..(bi + 1) * nb];
                for j in 0..=i {
                    let (bj, sj) = self.base[j];
                    let v = si * sj * row[bj];
                    self.schur[i * m + j] = v;
                    self.schur[j * m + i] = v;
                }
            }
        }
        // Factor. A row that depends linearly on earlier ones (a state bound fixed by
        // rotor bounds that are already active) has a zero pivot: drop it from the
        // active set (it holds with the others, or the KKT check adds it back) and refactor.
        // One factorization that skips dependent rows (zero pivot): a state bound fixed by
        // active rotor bounds is dropped and remembered; if the plan then violates it,
        // the soft bound is relaxed (its penalty is active) rather than added back (see
        // `collect_violations`).
        self.schur_work[..m * m].copy_from_slice(&self.schur[..m * m]);
        self.lambda[..m].copy_from_slice(&self.rhs[..m]);
        let kept = cholesky_skip_solve(
            &mut self.schur_work[..m * m],
            &mut self.lambda[..m],
            &mut self.keep[..m],
            m,
            budget,
        )
        .ok_or(DeclineReason::Deadline)?;
        if kept == 0 {
            return Err(DeclineReason::Degenerate);
        }
        let mut w = 0;
        for j in 0..m {
            if self.keep[j] {
                self.active[w] = self.active[j];
                self.lambda[w] = self.lambda[j];
                w += 1;
            } else if let Constraint::Row { k, row, upper } = self.active[j] {
                let nr = self.nr();
                self.dependent[k * nr + row] = Side::of(upper);
            }
        }
        self.active.truncate(w);
        let m = w;
        // final pass with g + C' lambda
        self.reset_terms();
        for j in 0..m {
            let c = self.active[j];
            let l = self.lambda[j];
            self.add_row_term(&c, l);
        }
        self.pass(x0, false, self.horizon);
        if self.xs.iter().any(|x| !x.iter().all(|v| v.is_finite())) {
            return Err(DeclineReason::NonFinite);
        }
        Ok(())
    }
}

/// Dot product with four partial sums (lets the compiler use SIMD lanes; the order of
/// the additions is fixed, so results are reproducible bit for bit).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// Cholesky factorization of the symmetric `m x m` row-major `S` that skips rows whose
/// pivot vanishes (rows linearly dependent on the kept rows before them), then solves
/// `S_kept x = b_kept` in place. `keep[j]` tells which rows were kept; `b[j]` of a
/// skipped row is set to 0. Returns the number of kept rows. One `O(m^3 / 3)` pass.
///
/// The factor `L` overwrites the lower triangle row by row; a skipped row and its column
/// are zeroed, so every inner product runs over contiguous rows without a branch.
/// `None` when `budget`'s deadline passes (read every 16 rows).
fn cholesky_skip_solve(
    s: &mut [f64],
    b: &mut [f64],
    keep: &mut [bool],
    m: usize,
    budget: &StepBudget,
) -> Option<usize> {
    let mut kept = 0;
    for j in 0..m {
        if j % 16 == 15 && budget.expired() {
            return None;
        }
        let orig = s[j * m + j];
        let d = {
            let row_j = &s[j * m..j * m + j];
            orig - dot(row_j, row_j)
        };
        if d.is_nan() || d <= 1e-10 * orig.abs() || !d.is_finite() {
            keep[j] = false;
            for k in 0..m {
                s[j * m + k] = 0.0;
            }
            for i in (j + 1)..m {
                s[i * m + j] = 0.0;
            }
            continue;
        }
        keep[j] = true;
        kept += 1;
        let d = d.sqrt();
        s[j * m + j] = d;
        let (head, tail) = s.split_at_mut((j + 1) * m);
        let row_j = &head[j * m..j * m + j];
        for i in (j + 1)..m {
            let row_i = &mut tail[(i - j - 1) * m..(i - j) * m];
            let v = row_i[j] - dot(&row_i[..j], row_j);
            row_i[j] = v / d;
        }
    }
    for i in 0..m {
        if !keep[i] {
            b[i] = 0.0;
            continue;
        }
        let v = b[i] - dot(&s[i * m..i * m + i], &b[..i]);
        b[i] = v / s[i * m + i];
    }
    for i in (0..m).rev() {
        if !keep[i] {
            continue;
        }
        let mut v = b[i];
        for k in (i + 1)..m {
            v -= s[k * m + i] * b[k];
        }
        b[i] = v / s[i * m + i];
    }
    Some(kept)
}
