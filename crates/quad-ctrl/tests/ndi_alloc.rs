#![allow(unsafe_code)]
//! `Ndi::step` performs no heap allocation after construction (counting global allocator).

use quad_ctrl::ndi::{Ndi, NdiSettings};
use quad_ctrl::scenario::Scenario;
use quad_ctrl::sensors::Sensors;
use quad_ctrl::{Controller, Observation};
use quad_dyn::prelude::*;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts allocations made by the thread that enabled counting (the test harness's
/// own threads allocate at unpredictable times and are not counted).
struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if ACTIVE.try_with(|a| a.get()).unwrap_or(false) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn step_is_allocation_free() {
    let sc = Scenario::s1();
    let model = Quadrotor::new(sc.params).unwrap();
    let mut ctrl = Ndi::new(model, sc.reference, NdiSettings::default()).unwrap();
    let mut disturbance = sc.wind.build(sc.seed).unwrap();
    let mut sensors = Sensors::new(&sc.sensor_noise, sc.seed);
    let mut x = sc.x0;
    let mut u = model.hover_input();
    let mut during = 0usize;
    // 15 s of S1 (past the first wind peak), plus a few bad observations
    for k in 0..750 {
        let t = k as f64 * 0.02;
        let mut obs = Observation {
            state: x,
            measurement: sensors.measure(&x),
            last_input: u,
        };
        if k % 100 == 50 {
            obs.state[1] = f64::NAN;
            obs.measurement[1] = f64::NAN;
        }
        let before = ALLOCS.load(Ordering::SeqCst);
        ACTIVE.with(|a| a.set(true));
        let r = ctrl.step(t, &obs);
        ACTIVE.with(|a| a.set(false));
        during += ALLOCS.load(Ordering::SeqCst) - before;
        if let Ok(cmd) = r {
            u = sc.limits.saturate(&sc.params, &cmd).0;
        }
        for i in 0..20 {
            let f = disturbance.step_force(t + i as f64 * 1e-3);
            x = rk4_step(&model, &x, &u, &f, 1e-3);
        }
    }
    assert_eq!(during, 0, "allocations inside step");
    // the counter does see allocations on this thread
    let before = ALLOCS.load(Ordering::SeqCst);
    ACTIVE.with(|a| a.set(true));
    let v = std::hint::black_box(vec![1u8; 16]);
    ACTIVE.with(|a| a.set(false));
    drop(v);
    assert!(ALLOCS.load(Ordering::SeqCst) > before);
    assert!((x.position() - sc.reference.sample(15.0).pos).norm() < 0.5);
}
