//! Fuzzed inputs to the C ABI (every settings field, states, times, setpoints): no
//! panic, every code documented, `*out` NULL on error, and a finite command whenever the
//! code is >= 0.
#![allow(unsafe_code)]

use core::ptr::null_mut;
use quad_dyn::State;
use quadrs::*;

mod common;
use common::*;

/// A small seeded generator (no dependency): xorshift64*.
struct Gen(u64);

impl Gen {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn pick<T: Copy>(&mut self, v: &[T]) -> T {
        v[(self.next() % v.len() as u64) as usize]
    }
    /// A value from the edge cases, or a default scaled, or a uniform one.
    fn float(&mut self, default: f64) -> f64 {
        const EDGE: [f64; 12] = [
            0.0,
            -0.0,
            -1.0,
            1e-300,
            1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0,
            0.5,
        ];
        match self.next() % 4 {
            0 => self.pick(&EDGE),
            1 => default * (1.0 + (self.next() % 100) as f64 / 100.0),
            _ => default,
        }
    }
}

/// Every field of every settings struct, and states, times, setpoints: drawn from edge
/// cases (NaN, infinities, 0, huge) around the defaults. Whatever the input: no panic
/// (no `ErrPanic`), every code documented, `*out` NULL on error, and a finite command
/// whenever the code is >= 0.
#[test]
fn fuzzed_inputs_give_documented_codes_and_finite_commands() {
    let documented: Vec<i32> = QuadrsCode::all().iter().map(|c| *c as i32).collect();
    let mut g = Gen(0x9e37_79b9_7f4a_7c15);
    let mut built = 0;
    for case in 0..100 {
        let mut p = params();
        if g.next().is_multiple_of(8) {
            match g.next() % 3 {
                0 => p.mass = g.float(p.mass),
                1 => p.ix = g.float(p.ix),
                _ => p.km = g.float(p.km),
            }
        }
        let mut s = mpc_settings();
        if g.next().is_multiple_of(6) {
            s.horizon = g.pick(&[0, 1, 2, 5, 20, 10_001, usize::MAX]);
        }
        if g.next().is_multiple_of(6) {
            s.dt = g.float(s.dt);
        }
        if g.next().is_multiple_of(6) {
            s.state_constraints = g.pick(&[0, 1, 1, 2, -1]);
        }
        if g.next().is_multiple_of(6) {
            s.vz_max = g.float(s.vz_max);
        }
        if g.next().is_multiple_of(6) {
            s.max_tilt = g.float(s.max_tilt);
        }
        let i = (g.next() % 12) as usize;
        if g.next().is_multiple_of(6) {
            s.q[i] = g.float(s.q[i]);
        }
        let j = (g.next() % 4) as usize;
        if g.next().is_multiple_of(6) {
            s.r[j] = g.float(s.r[j]);
        }
        if g.next().is_multiple_of(6) {
            s.deadline = g.pick(&[0.0, 0.0, 1e-9, 1e-3, -1.0, f64::NAN, f64::INFINITY]);
        }
        if g.next().is_multiple_of(6) {
            s.vz_soft = g.pick(&[0, 1, 1, 3]);
        }
        if g.next().is_multiple_of(6) {
            s.fast_path = g.pick(&[0, 1, 1, 1]);
        }
        if g.next().is_multiple_of(6) {
            s.max_iter = g.pick(&[0, 1, 5, 100, u32::MAX]);
        }
        if g.next().is_multiple_of(6) {
            s.tol = g.float(s.tol);
        }
        if g.next().is_multiple_of(6) {
            s.max_speed_ratio = g.float(s.max_speed_ratio);
        }
        if g.next().is_multiple_of(6) {
            s.max_position_error = g.float(s.max_position_error);
        }
        let (rc, m) = new_mpc(&p, &s);
        assert!(documented.contains(&rc), "case {case}: code {rc}");
        assert_ne!(rc, code(QuadrsCode::ErrPanic), "case {case}");
        if rc != OK {
            assert!(!last_error().is_empty());
            continue;
        }
        built += 1;
        for k in 0..8 {
            let mut x = State::zeros();
            for v in x.iter_mut() {
                *v = if g.next().is_multiple_of(3) {
                    g.float(0.3)
                } else {
                    0.0
                };
            }
            let t = if g.next().is_multiple_of(10) {
                g.float(1.0)
            } else {
                k as f64 * 0.02
            };
            if g.next().is_multiple_of(5) {
                let n = (g.next() % 30) as usize;
                let rows: Vec<[f64; 7]> = (0..n.max(1))
                    .map(|_| core::array::from_fn(|_| g.float(1.0)))
                    .collect();
                // SAFETY: `rows` holds n.max(1) >= n rows.
                let rc = unsafe { quadrs_mpc_set_reference(m, rows.as_ptr().cast(), n) };
                assert!(documented.contains(&rc) && rc <= 0, "case {case}: {rc}");
            }
            let (rc, u) = step(m, t, &x);
            assert!(documented.contains(&rc), "case {case}: code {rc}");
            assert_ne!(rc, code(QuadrsCode::ErrPanic), "case {case}");
            if rc >= 0 {
                assert!(u.iter().all(|v| v.is_finite()), "case {case}: {u:?}");
            } else {
                assert_eq!(u[0].to_bits(), 0x7ff8_dead_beef_0001, "untouched");
            }
        }
        // SAFETY: live object.
        unsafe { quadrs_mpc_free(m) };
    }
    assert!(built > 10, "enough valid settings drawn: {built}");
    // NDI, ANDI and the UKF, fuzzed the same way
    for case in 0..100 {
        let p = params();
        let mut n = ndi_settings();
        if g.next().is_multiple_of(6) {
            n.dt = g.float(n.dt);
        }
        if g.next().is_multiple_of(6) {
            n.kp[0] = g.float(n.kp[0]);
        }
        if g.next().is_multiple_of(6) {
            n.att_kd[2] = g.float(n.att_kd[2]);
        }
        if g.next().is_multiple_of(6) {
            n.max_tilt = g.float(n.max_tilt);
        }
        if g.next().is_multiple_of(6) {
            n.accel_filter_hz = g.float(n.accel_filter_hz);
        }
        let mut f = ukf_settings();
        f.dt = n.dt;
        if g.next().is_multiple_of(6) {
            f.substeps = g.pick(&[0, 1, 1, 3]);
        }
        if g.next().is_multiple_of(6) {
            f.measurement = g.pick(&[0, 0, 1, 2]);
        }
        if g.next().is_multiple_of(6) {
            f.process_noise.wind = g.float(f.process_noise.wind);
        }
        if g.next().is_multiple_of(6) {
            f.sensor_noise.position = g.float(f.sensor_noise.position);
        }
        if g.next().is_multiple_of(6) {
            f.x0[1] = g.float(0.0);
        }
        let (mut nd, mut an, mut uk) = (null_mut(), null_mut(), null_mut());
        // SAFETY: valid pointers.
        let rcs = unsafe {
            [
                quadrs_ndi_new(&p, &n, &mut nd),
                quadrs_andi_new(&p, &n, &f, &mut an),
                quadrs_ukf_new(&p, &f, &mut uk),
            ]
        };
        for rc in rcs {
            assert!(documented.contains(&rc) && rc <= 0, "case {case}: {rc}");
        }
        for k in 0..6 {
            let x: [f64; 12] = core::array::from_fn(|_| {
                if g.next().is_multiple_of(3) {
                    g.float(0.2)
                } else {
                    0.0
                }
            });
            let ua: [f64; 4] = core::array::from_fn(|_| g.float(1.1));
            let t = k as f64 * 0.02;
            let mut u = [f64::from_bits(0x7ff8_dead_beef_0001); 4];
            // SAFETY: valid pointers; NULL objects are refused.
            let rcs = unsafe {
                [
                    quadrs_ndi_step(nd, t, x.as_ptr(), u.as_mut_ptr()),
                    quadrs_andi_step(an, t, x.as_ptr(), ua.as_ptr(), u.as_mut_ptr()),
                    quadrs_ukf_predict(uk, ua.as_ptr()),
                    quadrs_ukf_update(uk, x.as_ptr()),
                ]
            };
            for rc in rcs {
                assert!(documented.contains(&rc), "case {case}: {rc}");
                assert_ne!(rc, code(QuadrsCode::ErrPanic));
            }
            if rcs[0] >= 0 || rcs[1] >= 0 {
                assert!(u.iter().all(|v| v.is_finite()), "case {case}: {u:?}");
            }
        }
        // SAFETY: live objects or NULL.
        unsafe {
            quadrs_ndi_free(nd);
            quadrs_andi_free(an);
            quadrs_ukf_free(uk);
        }
    }
}
