//! Loader of the recorded hard MPC states (`benches/data/hard_states_N*.txt`), shared by
//! `benches/mpc.rs` and `examples/record_hard_states.rs` (included with `#[path]`).
//!
//! File format (text, one state per line, written by `record_hard_states -- record`):
//! ```text
//! # comment lines (generator command, settings)
//! reference <x> <y> <z> <yaw>          hover reference of the flights (m, rad)
//! <seq> <kind> <t> <x_0> ... <x_11>     one closed-loop control instant (s, state units)
//! ```
//! Lines of one `seq` are consecutive control instants of one flight, in order; replaying
//! them in order with a reset MPC at the start of each `seq` gives the warm-start
//! sequence the MPC saw in flight.

#![allow(dead_code)]

use quad_dyn::{AnyReference, Hover, State, NX};

/// One recorded flight: its start kind and its closed-loop states.
#[derive(Debug, Clone)]
pub struct Flight {
    /// Start kind (`quad_ctrl::studies::envelope::StartKind::as_str`) with a random
    /// start's index, e.g. `random3`.
    pub kind: String,
    /// `(t, x)` at each control instant (s, absolute state).
    pub states: Vec<(f64, State)>,
}

/// The recorded states of one horizon.
#[derive(Debug, Clone)]
pub struct HardStates {
    /// The hover reference the flights tracked.
    pub reference: AnyReference,
    /// The flights, in file order.
    pub flights: Vec<Flight>,
}

impl HardStates {
    /// Number of states over every flight.
    pub fn len(&self) -> usize {
        self.flights.iter().map(|f| f.states.len()).sum()
    }
}

/// Path of the file for horizon `n`.
pub fn path(n: usize) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("benches/data")
        .join(format!("hard_states_N{n}.txt"))
}

/// Parse a file's text (panics with the line on a malformed file: this is bench data).
pub fn parse(text: &str) -> HardStates {
    let mut reference = None;
    let mut flights: Vec<Flight> = Vec::new();
    let mut last_seq = None;
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |s: &str| -> f64 {
            s.parse()
                .unwrap_or_else(|_| panic!("line {}: bad number {s:?}", ln + 1))
        };
        if f[0] == "reference" {
            assert_eq!(f.len(), 5, "line {}: reference x y z yaw", ln + 1);
            reference = Some(AnyReference::Hover(Hover {
                pos: quad_dyn::prelude::Vector3::new(num(f[1]), num(f[2]), num(f[3])),
                yaw: num(f[4]),
            }));
            continue;
        }
        assert_eq!(f.len(), 3 + NX, "line {}: seq kind t x0..x11", ln + 1);
        let seq: usize = f[0].parse().expect("seq index");
        let mut x = State::zeros();
        for i in 0..NX {
            x[i] = num(f[3 + i]);
        }
        if last_seq != Some(seq) {
            flights.push(Flight {
                kind: f[1].to_string(),
                states: Vec::new(),
            });
            last_seq = Some(seq);
        }
        flights
            .last_mut()
            .expect("pushed above")
            .states
            .push((num(f[2]), x));
    }
    HardStates {
        reference: reference.expect("a reference line"),
        flights,
    }
}

/// Load the file for horizon `n`.
pub fn load(n: usize) -> std::io::Result<HardStates> {
    Ok(parse(&std::fs::read_to_string(path(n))?))
}

/// CPU time of the calling thread (ns), `clock_gettime(CLOCK_THREAD_CPUTIME_ID)`
/// (Linux): on a shared machine, the time the thread ran, without the time it waited for
/// a core (wall-clock `Instant` includes that, and at load averages of 10+ on 2 cores it
/// dominates). Nanosecond resolution: the scheduler's runtime of the running thread
/// (`/proc/thread-self/schedstat`, used before, ticks in jiffies on this machine: 4 ms
/// steps, which made per-state medians of fast steps read 0).
pub struct ThreadClock {
    /// The clock's own cost per reading pair (ns), subtracted by [`ThreadClock::time`].
    overhead: u64,
}

#[cfg(target_os = "linux")]
fn thread_cpu_ns() -> Option<u64> {
    #[repr(C)]
    struct Timespec {
        tv_sec: i64,
        tv_nsec: i64,
    }
    extern "C" {
        fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then(|| ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64)
}

#[cfg(not(target_os = "linux"))]
fn thread_cpu_ns() -> Option<u64> {
    None
}

impl ThreadClock {
    /// The clock (`None` when the thread CPU clock cannot be read); it measures the
    /// thread that reads it.
    pub fn new() -> Option<Self> {
        let mut c = Self { overhead: 0 };
        c.now()?;
        let mut pairs: Vec<u64> = (0..200)
            .filter_map(|_| {
                let a = c.now()?;
                let b = c.now()?;
                Some(b.saturating_sub(a))
            })
            .collect();
        pairs.sort_unstable();
        c.overhead = pairs.get(pairs.len() / 2).copied().unwrap_or(0);
        Some(c)
    }

    /// CPU time of this thread so far (ns).
    pub fn now(&mut self) -> Option<u64> {
        thread_cpu_ns()
    }

    /// CPU time of `f` (s), the clock's own cost subtracted, and its result.
    pub fn time<R>(&mut self, f: impl FnOnce() -> R) -> (f64, R) {
        let a = self.now().unwrap_or(0);
        let r = f();
        let b = self.now().unwrap_or(0);
        (
            b.saturating_sub(a).saturating_sub(self.overhead) as f64 * 1e-9,
            r,
        )
    }
}
