//! C ABI objects on different threads are independent, and the last-error message is
//! per thread.
#![allow(unsafe_code)]

use quad_dyn::State;
use quadrs::*;

mod common;
use common::*;

/// Objects are `Send`: one per thread, run in parallel, same commands as serially.
#[test]
fn objects_on_different_threads_are_independent() {
    let serial: Vec<u64> = {
        let m = mpc_ok(&mpc_settings());
        let out = (0..20)
            .map(|k| step(m, k as f64 * 0.02, &State::zeros()).1[0].to_bits())
            .collect();
        // SAFETY: live object.
        unsafe { quadrs_mpc_free(m) };
        out
    };
    let handles: Vec<_> = (0..2)
        .map(|_| {
            std::thread::spawn(|| {
                let m = mpc_ok(&mpc_settings());
                let out: Vec<u64> = (0..20)
                    .map(|k| step(m, k as f64 * 0.02, &State::zeros()).1[0].to_bits())
                    .collect();
                // SAFETY: live object, used by this thread only.
                unsafe { quadrs_mpc_free(m) };
                out
            })
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), serial);
    }
    // last-error messages are per thread
    let mut s = mpc_settings();
    s.horizon = 0;
    assert_eq!(new_mpc(&params(), &s).0, code(QuadrsCode::ErrSettings));
    let other = std::thread::spawn(last_error).join().unwrap();
    assert_eq!(other, "");
    assert!(last_error().contains("horizon"));
}
