//! The rows of the QP as the fast path holds them: which side of a bound a row is at,
//! one inequality held as an equality in the active set, and a state row's functional
//! by its nonzeros.

use quad_dyn::{State, NX};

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
/// row values and terms computed on every plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct SparseRow {
    idx: [usize; NX],
    coef: [f64; NX],
    len: usize,
}

impl SparseRow {
    pub(super) fn new(c: &State) -> Self {
        let mut r = Self {
            idx: [0; NX],
            coef: [0.0; NX],
            len: 0,
        };
        for (i, &v) in c.iter().enumerate() {
            if v != 0.0 {
                r.idx[r.len] = i;
                r.coef[r.len] = v;
                r.len += 1;
            }
        }
        r
    }

    /// `c' x`.
    #[inline(always)]
    pub(super) fn value(&self, x: &State) -> f64 {
        let mut v = 0.0;
        for t in 0..self.len {
            v += self.coef[t] * x[self.idx[t]];
        }
        v
    }

    /// `q += w c`.
    #[inline(always)]
    pub(super) fn add_to(&self, q: &mut State, w: f64) {
        for t in 0..self.len {
            q[self.idx[t]] += w * self.coef[t];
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
