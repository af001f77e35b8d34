//! What a controller tracks: a built-in reference (the report's figure-8 or a hover
//! point), or the setpoints a flight stack gives it at run time.
//!
//! A flight stack has its own setpoints, so every controller takes
//! [`Setpoint::set_hover`] (hold a point) and [`Setpoint::set_reference`] (a table of rows
//! `[x y z vx vy vz yaw]`, m, m/s, rad, one per control period from now):
//! * the rows are anchored at the time of the next control step: row `k` is the reference
//!   at `t_step + k dt` (for the MPC: stage `k` of the horizon), and a table set once
//!   plays out over time;
//! * fewer rows than asked for hold the last one;
//! * the acceleration a controller feeds forward (NDI) is the difference of consecutive
//!   velocity rows over `dt` (zero beyond the last row);
//! * the capacity is fixed at construction (the MPC's: `N + 1` rows), so setting a table
//!   allocates nothing.

use crate::error::CtrlError;
use nalgebra::Vector3;
use quad_dyn::{AnyReference, Hover, RefPoint, Reference};

/// Rows a controller without a horizon (LQR, NDI, ANDI) accepts in one table.
pub const DEFAULT_SETPOINT_ROWS: usize = 256;

/// Columns of a setpoint row: `[x y z vx vy vz yaw]`.
pub const SETPOINT_COLUMNS: usize = 7;

/// The reference a controller tracks (module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Setpoint {
    base: AnyReference,
    rows: Vec<[f64; SETPOINT_COLUMNS]>,
    len: usize,
    dt: f64,
    /// Time of row 0 (s); `None` until the first step after `set_reference`.
    anchor: Option<f64>,
}

impl Setpoint {
    /// Track `base`; tables of up to `capacity` rows (at least 1) spaced `dt` (s) apart.
    pub fn new(base: AnyReference, dt: f64, capacity: usize) -> Self {
        Self {
            base,
            rows: vec![[0.0; SETPOINT_COLUMNS]; capacity.max(1)],
            len: 0,
            dt,
            anchor: None,
        }
    }

    /// Hold the point `position` (m) with yaw 0, replacing any table or built-in reference.
    pub fn set_hover(&mut self, position: &Vector3<f64>) -> Result<(), CtrlError> {
        self.base = AnyReference::Hover(Hover::new(*position, 0.0)?);
        self.len = 0;
        self.anchor = None;
        Ok(())
    }

    /// Track `rows` (`[x y z vx vy vz yaw]` each, one per control period from the next
    /// step; module documentation). Fails, leaving the setpoint unchanged, when there are
    /// no rows, more than the capacity, or a non-finite entry.
    pub fn set_reference(&mut self, rows: &[[f64; SETPOINT_COLUMNS]]) -> Result<(), CtrlError> {
        if rows.is_empty() {
            return Err(CtrlError::InvalidSetting {
                name: "rows",
                reason: "a reference needs at least one row [x y z vx vy vz yaw]",
            });
        }
        if rows.len() > self.rows.len() {
            return Err(CtrlError::InvalidSetting {
                name: "rows",
                reason:
                    "more rows than this controller holds (its horizon + 1; 256 without a horizon)",
            });
        }
        if !rows.iter().flatten().all(|v| v.is_finite()) {
            return Err(CtrlError::InvalidSetting {
                name: "rows",
                reason: "every entry must be finite",
            });
        }
        self.rows[..rows.len()].copy_from_slice(rows);
        self.len = rows.len();
        self.anchor = None;
        Ok(())
    }

    /// Forget any table and track `base` again.
    pub fn set_base(&mut self, base: AnyReference) {
        self.base = base;
        self.len = 0;
        self.anchor = None;
    }

    /// Called at the start of each control step at `t` (s): a new table is anchored here.
    #[inline]
    pub fn begin_step(&mut self, t: f64) {
        if self.len > 0 && self.anchor.is_none() {
            self.anchor = Some(t);
        }
    }

    /// Whether a table (rather than the built-in reference) is tracked.
    pub fn has_table(&self) -> bool {
        self.len > 0
    }

    /// Rows of the current table (empty without one).
    pub fn table(&self) -> &[[f64; SETPOINT_COLUMNS]] {
        &self.rows[..self.len]
    }

    /// Row capacity.
    pub fn capacity(&self) -> usize {
        self.rows.len()
    }

    /// The built-in reference (tracked when there is no table).
    pub fn base(&self) -> &AnyReference {
        &self.base
    }

    fn row_point(&self, i: usize) -> RefPoint {
        let r = &self.rows[i];
        let next = (i + 1 < self.len).then(|| self.rows[i + 1]);
        let acc = match next {
            Some(n) => Vector3::new(n[3] - r[3], n[4] - r[4], n[5] - r[5]) / self.dt,
            None => Vector3::zeros(),
        };
        RefPoint {
            pos: Vector3::new(r[0], r[1], r[2]),
            vel: Vector3::new(r[3], r[4], r[5]),
            acc,
            yaw: r[6],
        }
    }
}

impl Reference for Setpoint {
    #[inline]
    fn sample(&self, t: f64) -> RefPoint {
        if self.len == 0 {
            return self.base.sample(t);
        }
        // before its first step a table reads from row 0
        let k = ((t - self.anchor.unwrap_or(t)) / self.dt).round();
        let i = if k.is_finite() && k > 0.0 {
            (k as usize).min(self.len - 1)
        } else {
            0
        };
        self.row_point(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_anchored_at_the_next_step_and_holds_its_last_row() {
        let mut s = Setpoint::new(AnyReference::default(), 0.02, 4);
        assert_eq!(s.sample(3.0), AnyReference::default().sample(3.0));
        let rows = [
            [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.1],
            [1.1, 2.0, 3.0, 5.0, 0.0, 0.0, 0.1],
            [1.2, 2.0, 3.0, 5.0, 0.0, 1.0, 0.2],
        ];
        s.set_reference(&rows).unwrap();
        s.begin_step(10.0);
        assert_eq!(s.sample(10.0).pos, Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(s.sample(10.02).vel, Vector3::new(5.0, 0.0, 0.0));
        assert_eq!(s.sample(10.04).yaw, 0.2);
        assert_eq!(
            s.sample(11.0).pos,
            Vector3::new(1.2, 2.0, 3.0),
            "holds the last"
        );
        // acceleration: difference of the velocity rows over dt
        assert!((s.sample(10.0).acc - Vector3::new(250.0, 0.0, 0.0)).norm() < 1e-9);
        assert_eq!(s.sample(11.0).acc, Vector3::zeros());
        // later steps do not re-anchor the same table
        s.begin_step(10.5);
        assert_eq!(s.sample(10.02).vel[0], 5.0);
        // errors leave it unchanged
        assert!(s.set_reference(&[]).is_err());
        assert!(s.set_reference(&[[0.0; 7]; 5]).is_err());
        assert!(s.set_reference(&[[f64::NAN; 7]]).is_err());
        assert_eq!(s.table().len(), 3);
        s.set_hover(&Vector3::new(0.0, 0.0, 7.0)).unwrap();
        assert!(!s.has_table());
        assert_eq!(s.sample(100.0).pos, Vector3::new(0.0, 0.0, 7.0));
        assert!(s.set_hover(&Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
    }
}
