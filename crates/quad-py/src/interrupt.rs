//! Long calls that stay interruptible, and the last-line guard against panics.
//!
//! [`interruptible`] runs the work on a worker thread with the GIL released while the
//! calling thread waits in slices of [`POLL`] and checks for signals in between. When a
//! signal handler raises (Ctrl-C: `KeyboardInterrupt`), the run's [`Cancel`] flag is
//! raised and the exception is returned at once; the worker stops at its next check
//! (within one control step of a run) and its result is dropped. Every run, sweep and
//! study goes through it.
//!
//! [`guarded`] is the last line: a Rust panic in the work becomes `quadrs.InternalError`
//! instead of crossing into Python. No known path reaches it.
//!
//! [`lock`] takes the lock of an object whose interrupted call may still run on its
//! worker, waiting for it with signals checked (Ctrl-C stays prompt).

use crate::errors::internal_error;
use pyo3::prelude::*;
use quad_ctrl::sim::Cancel;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard, TryLockError};
use std::time::Duration;

/// Interval between two signal checks of a waiting call.
pub const POLL: Duration = Duration::from_millis(50);

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    format!("internal error in quadrs (please report): {what}")
}

/// Run `work` with the GIL released, turning a panic into `InternalError`.
pub fn guarded<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    py.detach(|| catch_unwind(AssertUnwindSafe(work)))
        .map_err(|p| internal_error(panic_message(p)))
}

/// Run `work(&cancel)` on a worker thread, checking for signals every [`POLL`] on the
/// calling thread (module documentation). `work` gets a [`Cancel`] flag to pass to the
/// runs it starts.
pub fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&Cancel) -> T + Send + 'static,
) -> PyResult<T> {
    interruptible_counted(py, move |cancel, _| work(cancel), |_| Ok(()))
}

/// [`interruptible`] for work that counts what it has finished (a sweep: runs, starts,
/// sigmas): every [`POLL`], after the signal check, and once at the end, the calling
/// thread hands the count to `tick` (a progress bar). An error from `tick` (Ctrl-C while
/// it runs Python code) cancels the work as a signal does.
pub fn interruptible_counted<T: Send + 'static>(
    py: Python<'_>,
    work: impl FnOnce(&Cancel, &AtomicUsize) -> T + Send + 'static,
    mut tick: impl FnMut(usize) -> PyResult<()>,
) -> PyResult<T> {
    let cancel = Cancel::new();
    let worker_cancel = cancel.clone();
    let done = Arc::new(AtomicUsize::new(0));
    let worker_done = done.clone();
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .name("quadrs-run".into())
        .spawn(move || {
            let r = catch_unwind(AssertUnwindSafe(|| work(&worker_cancel, &worker_done)));
            // The receiver is gone only when the call was interrupted: drop the result.
            let _ = tx.send(r);
        })
        .map_err(|e| internal_error(format!("cannot start a worker thread: {e}")))?;
    let mut rx = rx;
    let check = |tick: &mut dyn FnMut(usize) -> PyResult<()>| {
        py.check_signals()
            .and_then(|()| tick(done.load(Ordering::Relaxed)))
            .inspect_err(|_| cancel.cancel())
    };
    loop {
        // The receiver is moved into the GIL-free wait and back (it is `Send`, not `Sync`).
        let (got, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match got {
            Ok(Ok(v)) => {
                // A signal that arrived during the last slice is reported now, before
                // any Python object is built from the result.
                check(&mut tick)?;
                return Ok(v);
            }
            Ok(Err(p)) => return Err(internal_error(panic_message(p))),
            Err(RecvTimeoutError::Timeout) => check(&mut tick)?,
            Err(RecvTimeoutError::Disconnected) => {
                return Err(internal_error(
                    "internal error in quadrs: the worker vanished",
                ))
            }
        }
    }
}

/// Lock `m`, waiting (GIL released, signals checked every millisecond) while a worker
/// holds it, e.g. the step of an interrupted call that is still running. A lock left
/// poisoned by a panic is an `InternalError`.
pub fn lock<'a, T>(py: Python<'_>, m: &'a Mutex<T>) -> PyResult<MutexGuard<'a, T>> {
    loop {
        match m.try_lock() {
            Ok(g) => return Ok(g),
            Err(TryLockError::Poisoned(_)) => {
                return Err(internal_error(
                    "internal error in quadrs (please report): an earlier call panicked \
                     and left this object unusable; build a new one",
                ))
            }
            Err(TryLockError::WouldBlock) => {
                py.detach(|| std::thread::sleep(Duration::from_millis(1)));
                py.check_signals()?;
            }
        }
    }
}
