//! `quadrs.simulate`, `quadrs.simulate_many` and the `SimResult` they return.
//!
//! Python arguments are parsed into a pure-Rust [`RunSpec`] first; the run itself
//! (controller construction and the whole closed loop) happens on a worker thread with
//! the GIL released ([`crate::interrupt::interruptible`]: Ctrl-C stops it), and, for
//! `simulate_many`, on rayon worker threads.
//!
//! One concept per file: `run.rs` the spec of one run and `simulate`, `options.rs` the
//! parsing of Python arguments into a spec, `result.rs` the `SimResult`, `sweep.rs`
//! `simulate_many` and what every sweep shares (workers, a Dask client, progress bars,
//! `errors=`), `limits.rs` the stated size limits, checked before anything is allocated.

mod limits;
mod options;
mod result;
mod run;
mod sweep;

pub use limits::{
    controller_bytes, run_bytes, MAX_RUNS, MAX_SWEEP_BYTES, MAX_WORKERS,
    MPC_BYTES_PER_HORIZON_STEP, RUN_OVERHEAD_BYTES,
};
pub use options::{make_spec, options_from_dict, reference_arg};
pub use result::PySimResult;
pub use run::{run, simulate, RunSpec};
pub use sweep::{
    batch_size_py, client_arg, errors_arg, parse_configs, run_all, simulate_many,
    specs_from_configs, sweep_module, with_progress, workers_arg, workers_py, Errors,
};
