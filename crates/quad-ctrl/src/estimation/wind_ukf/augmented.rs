//! The report's 15-state augmented model (eq. 6.17): the state layout `z = [x; F]`
//! and the process model [`AugmentedModel`], the force a random walk.

#[cfg(doc)]
use super::WindUkf;
use crate::estimation::ukf::{map_set, ProcessModel, SigmaSet};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use quad_dyn::{Input, Quadrotor, State, NX};

/// Size of the augmented state `z = [x; F]`.
pub const NZ: usize = NX + 3;
/// Augmented state `[x (12); F_wind (3)]`.
pub type AugState = SVector<f64, NZ>;
/// Augmented covariance.
pub type AugCov = SMatrix<f64, NZ, NZ>;
/// Index of the first wind-force component in [`AugState`].
pub const IDX_WIND: usize = NX;
pub(super) const IDX_VEL: usize = 3;
pub(super) const IDX_EUL: usize = 6;

/// Cholesky order of [`WindUkf`]: attitude (angles, rates) first, then position,
/// velocity, wind, so that the last 9 columns of the factor leave the attitude
/// untouched (see [`AugmentedModel`]'s `propagate_set`).
pub const FACTOR_ORDER: [usize; NZ] = [6, 7, 8, 9, 10, 11, 0, 1, 2, 3, 4, 5, 12, 13, 14];

/// The augmented process model: RK4 of the quadrotor with the force held, force constant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentedModel {
    /// The quadrotor.
    pub model: Quadrotor,
    /// RK4 steps per propagation (>= 1).
    pub substeps: usize,
}

impl ProcessModel<NZ> for AugmentedModel {
    type Input = Input;

    fn propagate(&self, z: &AugState, u: &Input, dt: f64) -> AugState {
        let f = z.fixed_rows::<3>(IDX_WIND).into_owned();
        let mut x: State = z.fixed_rows::<NX>(0).into_owned();
        let n = self.substeps.max(1);
        let h = dt / n as f64;
        for _ in 0..n {
            x = quad_dyn::rk4_step(&self.model, &x, u, &f, h);
        }
        let mut out = *z;
        out.fixed_rows_mut::<NX>(0).copy_from(&x);
        out
    }

    fn input_is_finite(&self, u: &Input) -> bool {
        u.iter().all(|v| v.is_finite())
    }

    /// Exact shortcut: the attitude dynamics do not depend on position, velocity or
    /// force, and the translational dynamics are linear in them
    /// (`p' = v`, `m v' = R e3 T - A v + F - m g e3`). A point whose angles and rates
    /// equal the centre's therefore follows the centre's attitude trajectory, and RK4
    /// maps its translational offset `(dp, dv, dF)` linearly (the RK4 polynomial of the
    /// linear part, per axis). Such points cost a 3 x 3 product instead of an RK4
    /// run; [`WindUkf`] orders its Cholesky factor so that 18 of the 30 non-centre
    /// points are of this kind. Equal to the point-by-point propagation to rounding
    /// (tested).
    fn propagate_set(&self, xs: &SigmaSet<NZ, NZ>, u: &Input, dt: f64) -> SigmaSet<NZ, NZ> {
        let c = self.propagate(&xs.center, u, dt);
        let phi = self.translational_map(dt);
        let att0 = xs.center.fixed_rows::<6>(IDX_EUL);
        let map = |x: &AugState| -> AugState {
            if x.fixed_rows::<6>(IDX_EUL) == att0 {
                let d = x - xs.center;
                let mut y = c;
                for a in 0..3 {
                    let dz = Vector3::new(d[a], d[IDX_VEL + a], d[IDX_WIND + a]);
                    y[a] += phi.row(0).dot(&dz.transpose());
                    y[IDX_VEL + a] += phi.row(1).dot(&dz.transpose());
                    y[IDX_WIND + a] = x[IDX_WIND + a];
                }
                y
            } else {
                self.propagate(x, u, dt)
            }
        };
        map_set(xs, map)
    }
}

impl AugmentedModel {
    /// Per-axis RK4 map of the linear translational part over `dt` in
    /// `substeps` steps: `[dp, dv, dF] -> [dp, dv]` (rows 0, 1; row 2 is `dF`).
    pub(super) fn translational_map(&self, dt: f64) -> Matrix3<f64> {
        let p = self.model.params();
        let n = self.substeps.max(1);
        let h = dt / n as f64;
        #[rustfmt::skip]
        let a = Matrix3::new(
            0.0, 1.0, 0.0,
            0.0, -p.drag / p.mass, 1.0 / p.mass,
            0.0, 0.0, 0.0,
        ) * h;
        let a2 = a * a;
        let step = Matrix3::identity() + a + a2 * 0.5 + a2 * a / 6.0 + a2 * a2 / 24.0;
        let mut phi = Matrix3::identity();
        for _ in 0..n {
            phi = step * phi;
        }
        phi
    }
}
