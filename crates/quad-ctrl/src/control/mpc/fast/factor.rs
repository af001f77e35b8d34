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
        // The factor of the last solve is reused over the leading rows this set shares
        // with it (a correction removes rows and appends new ones at the end); else the
        // rotor rows go first: they are mutually independent, so a dependent row found
        // by the factorization is a state row.
        let mut from = self.reusable_rows();
        let mut reordered = from == 0;
        if reordered {
            self.rotor_rows_first();
            from = self.reusable_rows();
        }
        let m = self.active.len();
        // base solution with relaxed penalties (x0, references)
        self.reset_terms();
        self.pass(x0, false, self.horizon);
        if m == 0 {
            return Ok(());
        }
        loop {
            // rows from `from` on are rewritten below: until the factorization is done
            // only the rows before it are a valid factor
            self.factor_rows.truncate(from);
            self.gather_schur(from, budget)?;
            cholesky_skip_from(
                &mut self.schur_work,
                self.settings.max_active,
                &mut self.keep[..m],
                from,
                budget,
            )
            .ok_or(DeclineReason::Deadline)?;
            let rotor_skipped = (from..m)
                .any(|j| !self.keep[j] && matches!(self.active[j], Constraint::Rotor { .. }));
            if !rotor_skipped || reordered {
                break;
            }
            // a rotor row appended after state rows that it completes: factor again with
            // the rotor rows first, so that the state row is the one found dependent
            self.rotor_rows_first();
            from = self.reusable_rows();
            reordered = true;
        }
        let valid = (0..m).find(|&j| !self.keep[j]).unwrap_or(m);
        self.factor_rows.clear();
        self.factor_rows.extend_from_slice(&self.active[..valid]);
        // multipliers: S lambda = C z0 - d on the kept rows
        for j in 0..m {
            let (v, d) = self.row_value(&self.active[j], false);
            self.rhs[j] = v - d;
        }
        self.lambda[..m].copy_from_slice(&self.rhs[..m]);
        let kept = solve_factored(
            &self.schur_work,
            self.settings.max_active,
            &mut self.lambda[..m],
            &self.keep[..m],
        );
        if kept == 0 {
            return Err(DeclineReason::Degenerate);
        }
        // A row that depends linearly on earlier ones (a state bound fixed by rotor bounds
        // that are already active) had a zero pivot: it is dropped from the active set and
        // remembered; if the plan then violates it, the soft bound is relaxed (its penalty
        // is active) rather than added back (see `collect_violations`).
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

    /// Number of leading rows of the active set that the stored factor holds, in the
    /// same order (its rows are a factor of them whatever follows: the Cholesky factor's
    /// row `j` depends on rows `0..=j` only). Without the setup table the factor is not
    /// kept (the sensitivity gather averages both triangles).
    fn reusable_rows(&self) -> usize {
        if self.schur_table.is_empty() {
            return 0;
        }
        self.active
            .iter()
            .zip(&self.factor_rows)
            .take_while(|(a, f)| a == f)
            .count()
    }

    /// Move the rotor rows to the front of the active set (the order of the session-4
    /// solve, kept for a set that shares no rows with the stored factor).
    fn rotor_rows_first(&mut self) {
        let mut w = 0;
        for r in 0..self.active.len() {
            if matches!(self.active[r], Constraint::Rotor { .. }) {
                self.active.swap(w, r);
                w += 1;
            }
        }
    }

    /// Rows `from..m` of `S = C H^-1 C'` (lower triangle, columns `0..=i`) into the
    /// factor's storage (row stride `max_active`).
    fn gather_schur(&mut self, from: usize, budget: &StepBudget) -> Result<(), DeclineReason> {
        let m = self.active.len();
        let stride = self.settings.max_active;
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
            // symmetrize, into the lower triangle
            for i in from..m {
                for j in 0..=i {
                    self.schur_work[i * stride + j] =
                        0.5 * (self.schur[i * m + j] + self.schur[j * m + i]);
                }
            }
            return Ok(());
        }
        // entries from the table computed at setup (see `build_schur_table`), which is
        // exactly symmetric: the lower triangle, row by row (one table row per active row,
        // read in order). The deadline is read every 16 rows: at N = 200 the table has
        // 2400^2 entries and m^2 reads of it are the longest stretch of the step without
        // a check otherwise (measured: up to 2-3 ms of thread CPU at N = 50 with m near
        // `max_active`).
        let nb = self.n_base();
        for i in 0..m {
            self.base[i] = self.base_row(&self.active[i]);
        }
        for i in from..m {
            if i % 16 == 15 && budget.expired() {
                return Err(DeclineReason::Deadline);
            }
            let (bi, si) = self.base[i];
            let row = &self.schur_table[bi * nb..(bi + 1) * nb];
            let out = &mut self.schur_work[i * stride..i * stride + i + 1];
            for (o, &(bj, sj)) in out.iter_mut().zip(&self.base[..=i]) {
                *o = si * sj * row[bj];
            }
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

/// Cholesky factorization of the symmetric `m x m` matrix `S` (`m = keep.len()`; its
/// lower triangle row by row, row stride `stride`) that skips rows whose pivot vanishes
/// (rows linearly dependent on the kept rows before them): `keep[j]` tells which rows
/// were kept; a skipped row and its column are zeroed, so every inner product runs over
/// contiguous rows without a branch. The factor `L` overwrites the lower triangle.
///
/// Rows `0..from` must already hold the factor of the same leading rows (kept, from an
/// earlier call): the factor's row `j` depends on rows `0..=j` of `S` only, so the rows
/// from `from` on are computed against them, with the same operations in the same order
/// as a factorization from the first row: the result is the same bit for bit, and the
/// cost falls from `m^3 / 6` to about `(m^3 - from^3) / 6` multiply-adds.
/// `None` when `budget`'s deadline passes (read every 16 rows).
fn cholesky_skip_from(
    s: &mut [f64],
    stride: usize,
    keep: &mut [bool],
    from: usize,
    budget: &StepBudget,
) -> Option<()> {
    let m = keep.len();
    keep[..from].iter_mut().for_each(|k| *k = true);
    // the new rows against the kept factor rows 0..from (left-looking, row by row)
    for i in from..m {
        if i % 16 == 15 && budget.expired() {
            return None;
        }
        let (head, tail) = s.split_at_mut(i * stride);
        let row_i = &mut tail[..i];
        for c in 0..from {
            let row_c = &head[c * stride..c * stride + c];
            let v = row_i[c] - dot(&row_i[..c], row_c);
            row_i[c] = v / head[c * stride + c];
        }
    }
    // then column by column from `from` on (right-looking), skipping dependent rows
    for j in from..m {
        if j % 16 == 15 && budget.expired() {
            return None;
        }
        let orig = s[j * stride + j];
        let d = {
            let row_j = &s[j * stride..j * stride + j];
            orig - dot(row_j, row_j)
        };
        if d.is_nan() || d <= 1e-10 * orig.abs() || !d.is_finite() {
            keep[j] = false;
            s[j * stride..=j * stride + j].fill(0.0);
            for i in (j + 1)..m {
                s[i * stride + j] = 0.0;
            }
            continue;
        }
        keep[j] = true;
        let d = d.sqrt();
        s[j * stride + j] = d;
        let (head, tail) = s.split_at_mut((j + 1) * stride);
        let row_j = &head[j * stride..j * stride + j];
        for i in (j + 1)..m {
            let row_i = &mut tail[(i - j - 1) * stride..(i - j - 1) * stride + j + 1];
            let v = row_i[j] - dot(&row_i[..j], row_j);
            row_i[j] = v / d;
        }
    }
    Some(())
}

/// Solve `L L' x = b` in place on the kept rows of a factor from [`cholesky_skip_from`]
/// (`b[j]` of a skipped row is set to 0). Returns the number of kept rows.
fn solve_factored(s: &[f64], stride: usize, b: &mut [f64], keep: &[bool]) -> usize {
    let m = keep.len();
    let mut kept = 0;
    for i in 0..m {
        if !keep[i] {
            b[i] = 0.0;
            continue;
        }
        kept += 1;
        let v = b[i] - dot(&s[i * stride..i * stride + i], &b[..i]);
        b[i] = v / s[i * stride + i];
    }
    for i in (0..m).rev() {
        if !keep[i] {
            continue;
        }
        let mut v = b[i];
        for k in (i + 1)..m {
            v -= s[k * stride + i] * b[k];
        }
        b[i] = v / s[i * stride + i];
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use proptest::prelude::*;

    /// `S = G G'` with `G` of `m` rows: the first `rank` rows random, every later row a
    /// combination of rows before it when `dependent[i]`, else random (rows that the
    /// factorization must skip, as the active-set solve meets them).
    fn gram(m: usize, coeffs: &[f64], dependent: &[bool]) -> DMatrix<f64> {
        let k = 24;
        let mut g = DMatrix::<f64>::zeros(m, k);
        let mut c = coeffs.iter().cycle();
        for i in 0..m {
            if dependent[i] && i >= 2 {
                let (a, b) = (*c.next().unwrap(), *c.next().unwrap());
                let row = g.row(i - 1) * a + g.row(i / 2) * b;
                g.set_row(i, &row);
            } else {
                for j in 0..k {
                    g[(i, j)] = *c.next().unwrap();
                }
            }
        }
        &g * g.transpose()
    }

    fn lower(s: &DMatrix<f64>, stride: usize, rows: core::ops::Range<usize>, out: &mut [f64]) {
        for i in rows {
            for j in 0..=i {
                out[i * stride + j] = s[(i, j)];
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// A factorization resumed at row `from` over a stored factor of the leading rows
        /// is the factorization from the first row, bit for bit; and its solve is the
        /// dense Cholesky solve of the kept rows (nalgebra).
        #[test]
        fn resumed_factor_is_the_full_factor_bit_for_bit(
            m in 2usize..48,
            coeffs in proptest::collection::vec(-1.0f64..1.0, 64..256),
            dependent in proptest::collection::vec(proptest::bool::weighted(0.15), 48),
            from_frac in 0.0f64..=1.0,
            b in proptest::collection::vec(-10.0f64..10.0, 48),
        ) {
            let s = gram(m, &coeffs, &dependent);
            let stride = 50;
            let budget = StepBudget::new(None, None);
            let mut full = vec![0.0; stride * stride];
            lower(&s, stride, 0..m, &mut full);
            let mut keep_full = vec![true; m];
            cholesky_skip_from(&mut full, stride, &mut keep_full, 0, &budget).unwrap();
            // resume at any row before the first skipped one
            let valid = (0..m).find(|&j| !keep_full[j]).unwrap_or(m);
            let from = ((valid as f64) * from_frac).floor() as usize;
            let mut resumed = vec![f64::NAN; stride * stride];
            for i in 0..from {
                resumed[i * stride..=i * stride + i].copy_from_slice(&full[i * stride..=i * stride + i]);
            }
            lower(&s, stride, from..m, &mut resumed);
            let mut keep = vec![false; m];
            cholesky_skip_from(&mut resumed, stride, &mut keep, from, &budget).unwrap();
            prop_assert_eq!(&keep, &keep_full);
            for i in 0..m {
                for j in 0..=i {
                    prop_assert_eq!(
                        resumed[i * stride + j].to_bits(),
                        full[i * stride + j].to_bits(),
                        "row {} column {} (from {})", i, j, from
                    );
                }
            }
            // the solve on the kept rows: a backward-stable residual (the kept rows can be
            // nearly dependent, just above the skip threshold, so the solution itself is
            // ill-conditioned), and against nalgebra's dense Cholesky where it is not
            let mut x = b[..m].to_vec();
            let kept = solve_factored(&resumed, stride, &mut x, &keep);
            let idx: Vec<usize> = (0..m).filter(|&j| keep[j]).collect();
            prop_assert_eq!(kept, idx.len());
            let sk = DMatrix::from_fn(kept, kept, |i, j| s[(idx[i], idx[j])]);
            let bk = nalgebra::DVector::from_fn(kept, |i, _| b[idx[i]]);
            let xk = nalgebra::DVector::from_fn(kept, |i, _| x[idx[i]]);
            let residual = (&sk * &xk - &bk).amax();
            prop_assert!(residual <= 1e-9 * (sk.amax() * xk.amax() * kept as f64 + bk.amax()),
                "residual {} (m {}, kept {})", residual, m, kept);
            let dense = sk.clone().cholesky().expect("the kept rows are independent").solve(&bk);
            let cond = {
                let e = sk.symmetric_eigenvalues();
                e.max() / e.min()
            };
            if cond < 1e8 {
                let scale = dense.amax().max(1.0);
                for (i, &j) in idx.iter().enumerate() {
                    prop_assert!((x[j] - dense[i]).abs() <= 1e-12 * cond * scale,
                        "row {}: {} against {} (m {}, kept {}, condition {:e})", j, x[j], dense[i], m, kept, cond);
                }
            }
            for j in (0..m).filter(|&j| !keep[j]) {
                prop_assert_eq!(x[j], 0.0);
            }
        }
    }
}
