//! The stated size limits of a run and a sweep (memory, runs, workers) and their
//! checks, made before anything is allocated.

use super::run::RunSpec;
use crate::errors::size_error;
use pyo3::prelude::*;
use quad_ctrl::control::mpc::MAX_HORIZON;
use quad_ctrl::factory::{ControllerKind, ControllerSpec, Setup};
use quad_ctrl::sim::log::{SimLog, MAX_LOG_BYTES};

/// Memory a run takes besides its log (bytes): its spec, the Rust result and the
/// `SimResult` with its ten numpy arrays. Measured: 100 000 one-step runs of
/// `simulate_many` took 510 MB of resident memory, about 5 kB a run; 8 kB keeps a margin.
pub const RUN_OVERHEAD_BYTES: u128 = 8 << 10;

/// Bytes of memory a run takes: the Rust log, its numpy copy and the fixed
/// [`RUN_OVERHEAD_BYTES`].
pub fn run_bytes(spec: &RunSpec) -> u128 {
    2 * SimLog::bytes_for(spec.scenario.control_steps() as u128) + RUN_OVERHEAD_BYTES
}

/// Largest total memory of one `simulate_many` call (bytes): 8 GiB (Rust logs, their
/// numpy copies and the per-run overhead, [`run_bytes`]).
pub const MAX_SWEEP_BYTES: u128 = 8 << 30;

/// Memory of an MPC controller per horizon step (bytes), an upper bound: measured
/// (maximum resident set after construction and one step) 30 kB a step at N = 1000 to
/// 10 000 and 95 kB at N = 320, the largest horizon with the fast path's dense Schur
/// table.
pub const MPC_BYTES_PER_HORIZON_STEP: u128 = 100 << 10;

/// Memory of the controller a run builds (bytes): an MPC's grows with its horizon
/// ([`MPC_BYTES_PER_HORIZON_STEP`]); the other controllers' is fixed and small (in
/// [`RUN_OVERHEAD_BYTES`]). Options the factory refuses count 0 (the run reports them).
pub fn controller_bytes(spec: &RunSpec) -> u128 {
    let setup = Setup::from_scenario(&spec.scenario);
    let parsed = ControllerKind::from_name(&spec.controller)
        .and_then(|k| ControllerSpec::parse(k, &setup, spec.options.clone()));
    match parsed {
        Ok(ControllerSpec::Mpc(s)) => {
            MPC_BYTES_PER_HORIZON_STEP * s.horizon.min(MAX_HORIZON) as u128
        }
        _ => 0,
    }
}

/// Largest `workers` of `simulate_many`.
pub const MAX_WORKERS: i64 = 256;

/// Largest number of configurations of one `simulate_many` call.
pub const MAX_RUNS: usize = 1_000_000;

/// A run's log over [`MAX_LOG_BYTES`] is refused before anything runs.
pub(super) fn check_log_size(spec: &RunSpec) -> PyResult<()> {
    let steps = spec.scenario.control_steps() as u128;
    let bytes = SimLog::bytes_for(steps);
    if bytes > MAX_LOG_BYTES {
        return Err(size_error(format!(
            "`duration` x `control_rate` = {steps} logged steps would need {bytes} bytes, \
             over the limit of {MAX_LOG_BYTES} bytes per run"
        )));
    }
    Ok(())
}

/// The controllers alive at once (one per worker thread) with the logs of every run
/// must fit in [`MAX_SWEEP_BYTES`] (an MPC at a long horizon takes up to a gigabyte).
pub(super) fn check_controller_memory(specs: &[RunSpec], workers: Option<usize>) -> PyResult<()> {
    let threads = workers
        .unwrap_or_else(rayon::current_num_threads)
        .min(specs.len()) as u128;
    let largest = specs.iter().map(controller_bytes).max().unwrap_or(0);
    let logs: u128 = specs.iter().map(run_bytes).sum();
    let bytes = logs.saturating_add(threads * largest);
    if bytes > MAX_SWEEP_BYTES {
        return Err(size_error(format!(
            "`configs` with `workers` = {threads}: {threads} controllers of up to {largest} \
             bytes alive at once (an MPC takes {MPC_BYTES_PER_HORIZON_STEP} bytes per horizon \
             step) and the runs' logs would need {bytes} bytes in all, over the limit of \
             {MAX_SWEEP_BYTES} bytes per call; use fewer workers or shorter horizons"
        )));
    }
    Ok(())
}
