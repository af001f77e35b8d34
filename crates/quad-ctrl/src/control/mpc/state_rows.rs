//! The one list of state bounds of the QP (`StateRow`: vz, the tilt octagon, rates)
//! and how the settings choose it ([`MpcSettings::state_rows`]).

use super::settings::MpcSettings;
use quad_dyn::State;

/// The vertical-speed constraint of the QP, as the QP, its layout and the fast path
/// see it: the one typed form of the settings' `state_constraints`, `vz_soft`, `vz_max`
/// and `soft_penalty` ([`MpcSettings::vz_bound`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VzBound {
    /// No state constraint (the report's Table 4.1 configuration).
    None,
    /// `|vz_k| <= vz_max` (m/s), hard: the QP can be infeasible.
    Hard {
        /// Bound (m/s).
        vz_max: f64,
    },
    /// `|vz_k| <= vz_max + sigma_k`, exact penalty `rho sigma_k`: always feasible.
    Soft {
        /// Bound (m/s).
        vz_max: f64,
        /// Penalty per m/s of violation, per predicted step (cost units).
        rho: f64,
    },
}

impl VzBound {
    /// The bound (m/s) and, for a soft bound, its penalty; `None` without a bound.
    pub fn params(&self) -> Option<(f64, Option<f64>)> {
        match *self {
            Self::None => None,
            Self::Hard { vz_max } => Some((vz_max, None)),
            Self::Soft { vz_max, rho } => Some((vz_max, Some(rho))),
        }
    }

    /// Whether there is a bound at all.
    pub fn is_some(&self) -> bool {
        !matches!(self, Self::None)
    }

    /// Whether the bound is soft.
    pub fn is_soft(&self) -> bool {
        matches!(self, Self::Soft { .. })
    }
}

/// Which state bound a [`StateRow`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RowKind {
    /// `|vz| <= vz_max` (report eq. 4.27).
    Vz,
    /// A facet of the tilt octagon, `|a phi + b theta| <= a T` with `(a, b) = (d, T - d)`
    /// ([`MpcSettings::tilt_constraints`]).
    TiltRollFacet,
    /// `|a phi - b theta| <= a T`, `(a, b) = (d, T - d)`.
    TiltRollFacetMirrored,
    /// `|b phi + a theta| <= a T`.
    TiltPitchFacet,
    /// `|b phi - a theta| <= a T`.
    TiltPitchFacetMirrored,
    /// `|phidot| <= max_rate`.
    RollRate,
    /// `|thetadot| <= max_rate`.
    PitchRate,
    /// `|psidot| <= max_yaw_rate`.
    YawRate,
}

/// A two-sided bound on a linear function of the predicted state at every predicted
/// step `k = 1..N`: `|c' x_k| <= bound`, hard, or soft with the exact-penalty slack
/// `|c' x_k| <= bound + sigma_k`, `sigma_k >= 0`, cost `rho sigma_k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateRow {
    /// Which bound.
    pub kind: RowKind,
    /// The functional `c` (state layout).
    pub c: State,
    /// The bound (units of `c' x`: m/s for vz, rad for tilt).
    pub bound: f64,
    /// `Some(rho)`: soft with penalty `rho` per unit of violation; `None`: hard.
    pub rho: Option<f64>,
}

impl StateRow {
    /// A row on `c' x`.
    pub fn new(kind: RowKind, c: State, bound: f64, rho: Option<f64>) -> Self {
        Self {
            kind,
            c,
            bound,
            rho,
        }
    }

    /// A row on the single state component `index`.
    pub fn axis(kind: RowKind, index: usize, bound: f64, rho: Option<f64>) -> Self {
        let mut c = State::zeros();
        c[index] = 1.0;
        Self::new(kind, c, bound, rho)
    }

    /// `c' x`.
    #[inline]
    pub fn value(&self, x: &State) -> f64 {
        self.c.dot(x)
    }

    /// Whether the row is soft.
    pub fn is_soft(&self) -> bool {
        self.rho.is_some()
    }
}

/// Largest number of [`StateRow`]s (vz, the four tilt rows, the three rate rows).
pub const MAX_STATE_ROWS: usize = 8;

/// The state bounds of the QP, in order (a small fixed-capacity list, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateRows {
    rows: [StateRow; MAX_STATE_ROWS],
    len: usize,
}

impl Default for StateRows {
    fn default() -> Self {
        Self {
            rows: [StateRow::axis(RowKind::Vz, 5, 1.0, None); MAX_STATE_ROWS],
            len: 0,
        }
    }
}

impl StateRows {
    pub(crate) fn push(&mut self, r: StateRow) {
        // capacity is the number of kinds; settings push each kind at most once
        if self.len < MAX_STATE_ROWS {
            self.rows[self.len] = r;
            self.len += 1;
        }
    }

    /// The rows of a vz bound alone (no tilt or rate rows).
    pub fn from_vz(vz: VzBound) -> Self {
        let mut rows = Self::default();
        match vz {
            VzBound::None => {}
            VzBound::Hard { vz_max } => rows.push(StateRow::axis(RowKind::Vz, 5, vz_max, None)),
            VzBound::Soft { vz_max, rho } => {
                rows.push(StateRow::axis(RowKind::Vz, 5, vz_max, Some(rho)))
            }
        }
        rows
    }

    /// The rows.
    pub fn as_slice(&self) -> &[StateRow] {
        &self.rows[..self.len]
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of soft rows (slacks per predicted step).
    pub fn soft_count(&self) -> usize {
        self.as_slice().iter().filter(|r| r.is_soft()).count()
    }

    /// The vz bound among them.
    pub fn vz_bound(&self) -> VzBound {
        match self.as_slice().iter().find(|r| r.kind == RowKind::Vz) {
            None => VzBound::None,
            Some(r) => match r.rho {
                None => VzBound::Hard { vz_max: r.bound },
                Some(rho) => VzBound::Soft {
                    vz_max: r.bound,
                    rho,
                },
            },
        }
    }
}

impl MpcSettings {
    /// The state bounds of the QP in their one typed form: the vz bound (if any; without
    /// the report's, the envelope's [`MpcSettings::max_vertical_speed`]) first, then the
    /// four tilt rows and the three rate rows (if any).
    pub fn state_rows(&self) -> StateRows {
        let vz = match self.vz_bound() {
            VzBound::None if self.max_vertical_speed.is_finite() => VzBound::Soft {
                vz_max: self.max_vertical_speed,
                rho: self.envelope_penalty,
            },
            vz => vz,
        };
        let mut rows = StateRows::from_vz(vz);
        if self.tilt_constraints {
            let rho = Some(self.envelope_penalty);
            let t = self.max_tilt;
            let d = self.max_tilt.cos().sqrt().acos();
            let facet = |kind, cphi: f64, ctheta: f64| {
                let mut c = State::zeros();
                c[6] = cphi;
                c[7] = ctheta;
                StateRow::new(kind, c, d * t, rho)
            };
            rows.push(facet(RowKind::TiltRollFacet, d, t - d));
            rows.push(facet(RowKind::TiltRollFacetMirrored, d, d - t));
            rows.push(facet(RowKind::TiltPitchFacet, t - d, d));
            rows.push(facet(RowKind::TiltPitchFacetMirrored, t - d, -d));
        }
        if self.rate_constraints {
            let rho = Some(self.envelope_penalty);
            rows.push(StateRow::axis(RowKind::RollRate, 9, self.max_rate, rho));
            rows.push(StateRow::axis(RowKind::PitchRate, 10, self.max_rate, rho));
            rows.push(StateRow::axis(RowKind::YawRate, 11, self.max_yaw_rate, rho));
        }
        rows
    }
}

#[cfg(test)]
mod tests {
    use super::super::settings::DEFAULT_MAX_VERTICAL_SPEED;
    use super::*;
    use crate::error::CtrlError;

    /// The tilt octagon lies inside the cone `acos(cos phi cos theta) <= max_tilt` and
    /// touches it at its eight vertices.
    /// Without the report's vz bound the QP gets the envelope's, soft with the envelope
    /// penalty; with it, the report's bound and penalty govern; infinity removes it; the
    /// report's QPs have neither the envelope bound nor the tilt and rate rows.
    #[test]
    fn envelope_vz_bound_applies_only_without_the_report_bound() {
        let co = MpcSettings::control_only();
        assert_eq!(
            co.state_rows().vz_bound(),
            VzBound::Soft {
                vz_max: DEFAULT_MAX_VERTICAL_SPEED,
                rho: co.envelope_penalty
            }
        );
        let d = MpcSettings::default();
        assert_eq!(
            d.state_rows().vz_bound(),
            VzBound::Soft {
                vz_max: 1.5,
                rho: 1e4
            }
        );
        let off = MpcSettings {
            max_vertical_speed: f64::INFINITY,
            ..co
        };
        assert_eq!(off.state_rows().vz_bound(), VzBound::None);
        assert!(MpcSettings::report(false).state_rows().is_empty());
        assert_eq!(MpcSettings::report(true).state_rows().len(), 1);
        for bad in [1.9, 0.0, -1.0, f64::NAN] {
            let s = MpcSettings {
                max_vertical_speed: bad,
                ..co
            };
            assert!(
                matches!(
                    s.validate(),
                    Err(CtrlError::InvalidSetting {
                        name: "max_vertical_speed",
                        ..
                    })
                ),
                "{bad}"
            );
        }
    }

    #[test]
    fn tilt_octagon_is_inscribed_in_the_cone() {
        let s = MpcSettings::default();
        let rows = s.state_rows();
        let tilt_rows: Vec<&StateRow> = rows
            .as_slice()
            .iter()
            .filter(|r| r.c[6] != 0.0 || r.c[7] != 0.0)
            .collect();
        assert_eq!(tilt_rows.len(), 4);
        let inside = |phi: f64, theta: f64| {
            let mut x = State::zeros();
            x[6] = phi;
            x[7] = theta;
            tilt_rows
                .iter()
                .all(|r| r.value(&x).abs() <= r.bound + 1e-12)
        };
        let t = s.max_tilt;
        let mut touching = 0;
        for i in 0..3600 {
            let a: f64 = i as f64 * core::f64::consts::TAU / 3600.0;
            // the largest radius along direction a that the octagon allows
            let (c, sn) = (a.cos(), a.sin());
            let mut lo = 0.0f64;
            let mut hi = 2.0f64;
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if inside(m * c, m * sn) {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            let tilt: f64 = ((lo * c).cos() * (lo * sn).cos()).acos();
            assert!(tilt <= t + 1e-9, "direction {a}: tilt {tilt}");
            if (tilt - t).abs() < 1e-6 {
                touching += 1;
            }
        }
        assert!(
            touching >= 8,
            "touches the cone at its vertices: {touching}"
        );
    }
}
