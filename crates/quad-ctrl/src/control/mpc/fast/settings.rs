//! Settings of the fast path, with their defaults.

/// Settings of the fast path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FastSettings {
    /// Largest active set handled (rows of the Schur complement). Default 256.
    pub max_active: usize,
    /// Active-set corrections allowed after the first guess. Default 8.
    pub max_corrections: usize,
    /// Largest first guess tried without a warm start (the constraints violated by the
    /// unconstrained plan); larger cold problems go to the QP solver. Default 32.
    pub max_cold_active: usize,
    /// Primal feasibility tolerance on inactive constraints (N for rotors, the row's unit
    /// for state rows: m/s, rad, rad/s).
    /// Default 1e-9.
    pub tol_primal: f64,
    /// Iteration limit of the ADMM active-set predictor (`fastpath/admm.rs`) used when there is no
    /// usable warm start (a large cold guess, or the warm-started iteration declined);
    /// 0 turns it off. Default 200 (the first step of S1 needs 60; at N = 200 an iteration
    /// costs about 45 us on the 2-core machine, estimated from the cold starts in
    /// `docs/fastpath.md`, so the limit is about 9 ms).
    pub admm_max_iter: usize,
    /// ADMM penalty, relative to the curvature of the cost-to-go in each row
    /// (`R + B' P B` for the rotors, `P_vz,vz` for vz). Default 10 (measured on the
    /// first step of S1 at N = 200, docs/fastpath.md).
    pub admm_sigma: f64,
    /// Dual feasibility tolerance on multipliers, relative to `max(1, |lambda|_inf)`.
    /// Default 1e-9.
    pub tol_dual: f64,
    /// Iteration limit of the interior-point tier (`fast/ipm/`), which holds every row
    /// of the QP (rotor, vz, tilt and rate rows) and runs when the active-set tiers
    /// decline, before Clarabel; 0 (the default) turns it off. Off by default because on
    /// the recorded hard states it certifies (with its polish, `fast/ipm/polish.rs`) only
    /// a quarter to a half of the steps it is given, at 0.66 ms per iteration at N = 50,
    /// and a failed attempt adds its iterations to the step (docs/fastpath.md).
    pub ipm_max_iter: usize,
    /// Tolerance of the interior-point tier on each row's complementarity relative to
    /// its multiplier, `t lambda / max(1, lambda)` (the slack of an active row, the
    /// multiplier of an inactive one). Default 1e-9.
    pub ipm_tol: f64,
}

impl Default for FastSettings {
    fn default() -> Self {
        Self {
            max_active: 256,
            max_corrections: 8,
            max_cold_active: 32,
            tol_primal: 1e-9,
            admm_max_iter: 200,
            admm_sigma: 10.0,
            tol_dual: 1e-9,
            ipm_max_iter: 0,
            ipm_tol: 1e-9,
        }
    }
}
