//! The rows of the QP as the fast path holds them: which side of a bound a row is at,
//! one inequality held as an equality in the active set, and a state row's functional
//! by its nonzeros.

use quad_dyn::{MatA, State, NX};

/// Which side of a two-sided bound `|v| <= b` a row is at, if any: a relaxed soft bound
/// (its penalty active), a vz bound found dependent on active rotor bounds, or the
/// ADMM predictor's classification of a row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Side {
    /// Neither (inside the bound, not relaxed, not dependent).
    #[default]
    None,
    /// At or beyond the upper bound `+b`.
    Upper,
    /// At or beyond the lower bound `-b`.
    Lower,
}

impl Side {
    /// `Upper` for `true`, `Lower` for `false`.
    #[inline]
    pub fn of(upper: bool) -> Self {
        if upper {
            Self::Upper
        } else {
            Self::Lower
        }
    }

    /// `+1`, `-1`, or `0` for `None`: the sign of the bound.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            Self::None => 0.0,
            Self::Upper => 1.0,
            Self::Lower => -1.0,
        }
    }

    /// Whether a side is set.
    #[inline]
    pub fn is_some(self) -> bool {
        self != Self::None
    }
}

/// A state row's functional `c` by its nonzeros (the rows have one or two), for the
/// row values and terms computed on every plan and in the interior-point tier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct SparseRow {
    idx: [usize; NX],
    val: [f64; NX],
    len: usize,
}

impl SparseRow {
    pub(super) fn new(c: &State) -> Self {
        let mut r = Self {
            idx: [0; NX],
            val: [0.0; NX],
            len: 0,
        };
        for (i, &v) in c.iter().enumerate() {
            if v != 0.0 {
                r.idx[r.len] = i;
                r.val[r.len] = v;
                r.len += 1;
            }
        }
        r
    }

    /// `c' x`.
    #[inline(always)]
    pub(super) fn dot(&self, x: &State) -> f64 {
        // the rows of the QP have one or two terms: those without the loop (the same
        // sum, term by term, as the loop)
        match self.len {
            1 => 0.0 + self.val[0] * x[self.idx[0]],
            2 => (0.0 + self.val[0] * x[self.idx[0]]) + self.val[1] * x[self.idx[1]],
            _ => {
                let mut s = 0.0;
                for n in 0..self.len {
                    s += self.val[n] * x[self.idx[n]];
                }
                s
            }
        }
    }

    /// `x += a c`.
    #[inline(always)]
    pub(super) fn axpy(&self, a: f64, x: &mut State) {
        for n in 0..self.len {
            x[self.idx[n]] += a * self.val[n];
        }
    }

    /// `M += a c c'`.
    #[inline]
    pub(super) fn rank_one(&self, a: f64, m: &mut MatA) {
        for p in 0..self.len {
            for q in 0..self.len {
                m[(self.idx[p], self.idx[q])] += a * self.val[p] * self.val[q];
            }
        }
    }
}

/// One inequality of the QP held as an equality in the active set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Constraint {
    /// Rotor bound on input `i` at stage `k` (`0..N`), at its upper (`true`) or lower bound.
    Rotor {
        /// Stage.
        k: usize,
        /// Rotor index `0..4`.
        i: usize,
        /// Upper (`true`) or lower bound.
        upper: bool,
    },
    /// State row `row` of the QP ([`StateRows`](crate::control::mpc::StateRows) order: the vz bound first when there is
    /// one, then the tilt facets and the rate bounds), `|c' x_k| <= b`, at predicted step
    /// `k` (`1..=N`), at `+b` (`true`) or `-b`.
    Row {
        /// Predicted step.
        k: usize,
        /// Index of the row in the QP's state rows.
        row: usize,
        /// Upper (`true`) or lower bound.
        upper: bool,
    },
}
