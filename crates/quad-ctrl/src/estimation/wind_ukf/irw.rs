//! The 18-state integrated-random-walk model ANDI uses: the layout `[x; F; D]` and the
//! process model [`IrwModel`] around the 15-state one.

use super::augmented::{AugmentedModel, IDX_EUL, IDX_VEL, IDX_WIND, NZ};
#[cfg(doc)]
use super::{augmented::FACTOR_ORDER, settings::WindModel};
use crate::estimation::ukf::{map_set, ProcessModel, SigmaSet};
use nalgebra::{SVector, Vector3};
use quad_dyn::{Input, State, NX};

/// Size of the state with the wind rate, `[x (12); F (3); D (3)]`
/// ([`WindModel::IntegratedRandomWalk`]).
pub const NZI: usize = NZ + 3;
/// State `[x; F; D]` of [`WindModel::IntegratedRandomWalk`].
pub type IrwState = SVector<f64, NZI>;
/// Index of the first wind-rate component in [`IrwState`].
pub const IDX_WIND_RATE: usize = NZ;
/// Cholesky order of the 18-state filter (as [`FACTOR_ORDER`], the wind rate last).
pub const FACTOR_ORDER_IRW: [usize; NZI] =
    [6, 7, 8, 9, 10, 11, 0, 1, 2, 3, 4, 5, 12, 13, 14, 15, 16, 17];

/// The 18-state process model of [`WindModel::IntegratedRandomWalk`]: RK4 of the
/// quadrotor with the period's mean force `F + D dt / 2` held, then `F += D dt`, `D`
/// constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrwModel {
    /// The 15-state model (quadrotor and substeps).
    pub base: AugmentedModel,
}

impl ProcessModel<NZI> for IrwModel {
    type Input = Input;

    fn propagate(&self, z: &IrwState, u: &Input, dt: f64) -> IrwState {
        let d = z.fixed_rows::<3>(IDX_WIND_RATE).into_owned();
        let f = z.fixed_rows::<3>(IDX_WIND).into_owned() + d * (0.5 * dt);
        let mut x: State = z.fixed_rows::<NX>(0).into_owned();
        let n = self.base.substeps.max(1);
        let h = dt / n as f64;
        for _ in 0..n {
            x = quad_dyn::rk4_step(&self.base.model, &x, u, &f, h);
        }
        let mut out = *z;
        out.fixed_rows_mut::<NX>(0).copy_from(&x);
        for a in 0..3 {
            out[IDX_WIND + a] += d[a] * dt;
        }
        out
    }

    fn input_is_finite(&self, u: &Input) -> bool {
        u.iter().all(|v| v.is_finite())
    }

    /// The shortcut of [`AugmentedModel`]'s `propagate_set`: a point with the centre's
    /// angles and rates differs from it linearly, with the force offset
    /// `dF + dD dt / 2` held over the period.
    fn propagate_set(&self, xs: &SigmaSet<NZI, NZI>, u: &Input, dt: f64) -> SigmaSet<NZI, NZI> {
        let c = self.propagate(&xs.center, u, dt);
        let phi = self.base.translational_map(dt);
        let att0 = xs.center.fixed_rows::<6>(IDX_EUL);
        let map = |x: &IrwState| -> IrwState {
            if x.fixed_rows::<6>(IDX_EUL) == att0 {
                let d = x - xs.center;
                let mut y = c;
                for a in 0..3 {
                    let df = d[IDX_WIND + a] + d[IDX_WIND_RATE + a] * (0.5 * dt);
                    let dz = Vector3::new(d[a], d[IDX_VEL + a], df);
                    y[a] += phi.row(0).dot(&dz.transpose());
                    y[IDX_VEL + a] += phi.row(1).dot(&dz.transpose());
                    y[IDX_WIND + a] = x[IDX_WIND + a] + x[IDX_WIND_RATE + a] * dt;
                    y[IDX_WIND_RATE + a] = x[IDX_WIND_RATE + a];
                }
                y
            } else {
                self.propagate(x, u, dt)
            }
        };
        map_set(xs, map)
    }
}
