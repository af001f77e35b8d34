//! The per-step path allocates nothing after setup: a counting global allocator
//! (this test binary only) counts allocations made by the current thread.
#![allow(unsafe_code)]

use nalgebra::Vector3;
use quad_dyn::{
    linearize_hover, rk4_step, AnyReference, BandLimited, Disturbance, Figure8, Input, Params,
    Quadrotor, Reference, RotorLimits, State, StateExt, WindProfile,
};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn bump() {
    // try_with: the slot may be gone while the thread shuts down
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made by `f` on this thread.
fn count<R>(f: impl FnOnce() -> R) -> usize {
    let before = ALLOCS.with(|c| c.get());
    black_box(f());
    ALLOCS.with(|c| c.get()) - before
}

#[test]
fn counter_sees_allocations() {
    assert!(count(|| vec![1u8; 16]) >= 1);
}

#[test]
fn hot_path_allocates_nothing() {
    // setup (may allocate)
    let model = Quadrotor::new(Params::default()).unwrap();
    let mut x = State::from_blocks(
        &Vector3::new(0.1, 0.2, 0.3),
        &Vector3::new(1.0, -1.0, 0.5),
        &Vector3::new(0.2, -0.1, 0.3),
        &Vector3::new(0.5, 0.4, -0.3),
    );
    let h = model.params().hover_thrust();
    let u = Input::new(1.1 * h, 0.9 * h, 1.0 * h, 1.05 * h);
    let mut sine = Disturbance::report_gust();
    let mut band = Disturbance::from_profile(WindProfile::Band(
        BandLimited::new(Vector3::new(1.0, 0.5, 0.2), 0.5, 3).unwrap(),
    ));
    let mut noisy = Disturbance::from_profile(WindProfile::Constant(Vector3::x()))
        .with_noise(0.3, 11)
        .unwrap();
    let fig8 = Figure8::default();
    let any = AnyReference::Figure8(fig8);
    let lim = RotorLimits::default();
    let p = *model.params();

    let n = count(|| {
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let f = sine.step_force(t) + band.step_force(t) + noisy.step_force(t);
            let (us, _) = lim.saturate(&p, &u);
            x = rk4_step(&model, &x, &us, &f, 1e-3);
            black_box(model.derivative(&x, &u, &f));
            black_box(model.drift(&x, &f));
            black_box(model.input_matrix(&x));
            black_box(model.try_derivative(&x, &u, &f).unwrap());
            black_box(model.mixer().thrusts(&model.mixer().wrench(&u)));
            black_box(fig8.sample(t));
            black_box(any.sample(t));
            black_box(sine.mean_force(t));
        }
        black_box(linearize_hover(&model, 0.3));
        x
    });
    assert_eq!(n, 0, "{n} allocations on the hot path");
    assert!(x.iter().all(|v| v.is_finite()));
    assert!(x.position().norm() > 0.0);
}
