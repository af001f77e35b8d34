//! Control allocation: rotor thrusts for a wrench `[T, Mx, My, Mz]` within the rotor
//! limits, with priority roll/pitch moment > yaw moment > collective thrust. Shared by
//! NDI / ANDI and the envelope-safe LQR.

use nalgebra::Vector4;
use quad_dyn::{Input, Params};

/// `v` limited to `[lo, hi]` without panicking when rounding makes `lo > hi` (gives `hi`).
#[inline]
fn clampf(v: f64, lo: f64, hi: f64) -> f64 {
    v.max(lo).min(hi)
}

/// Rotor thrusts for a wrench `[T, Mx, My, Mz]` within `[fmin, fmax]` per rotor, with
/// priority roll/pitch moment > yaw moment > collective thrust. Returns the thrusts
/// and whether anything had to be clamped.
///
/// With the plus layout of [`quad_dyn::Mixer`], rotors 1 and 3 carry the pitch
/// moment `My = l (f3 - f1)`, rotors 2 and 4 the roll moment `Mx = l (f4 - f2)`; the
/// pair means `c13, c24` carry the thrust `T = 2 (c13 + c24)` and the yaw moment
/// `Mz = 2 k (c24 - c13)`, `k = Km / Kf`. So: (1) each half-difference is clamped to
/// `(fmax - fmin) / 2`; (2) the yaw split `c24 - c13` is clamped to what the pair
/// means allow given those differences; (3) `T` is clamped to what is left. Each step
/// is exact when no clamp is active, so a feasible wrench is reproduced exactly.
///
/// Why yaw before thrust: with thrust first, a sustained maximum-thrust demand (a
/// large climb error) leaves the yaw axis no authority at all, and the pair means are
/// then forced to values whose difference has an arbitrary sign; in the tilted-start
/// test that spun the vehicle up to 15 rad/s. Yaw before thrust costs at most the
/// collective margin the (small, in S1 zero-reference) yaw demand needs.
/// Non-finite wrench entries are treated as 0 (callers check finiteness first).
pub fn allocate(p: &Params, fmin: f64, fmax: f64, w: &Vector4<f64>) -> (Input, bool) {
    let l = p.arm;
    let k = p.yaw_ratio();
    let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
    let half = 0.5 * (fmax - fmin);
    let mut sat = !w.iter().all(|v| v.is_finite());
    // (1) roll/pitch half-differences
    let d24_des = fin(w[1]) / (2.0 * l);
    let d13_des = fin(w[2]) / (2.0 * l);
    let d24 = clampf(d24_des, -half, half);
    let d13 = clampf(d13_des, -half, half);
    sat |= d24 != d24_des || d13 != d13_des;
    // feasible pair means
    let (lo24, hi24) = (fmin + d24.abs(), fmax - d24.abs());
    let (lo13, hi13) = (fmin + d13.abs(), fmax - d13.abs());
    // (2) yaw: delta = c24 - c13 = Mz / (2 k)
    let delta_des = if k > 0.0 { fin(w[3]) / (2.0 * k) } else { 0.0 };
    let delta = clampf(delta_des, lo24 - hi13, hi24 - lo13);
    sat |= delta != delta_des;
    // (3) collective: c13 = (T/2 - delta) / 2 within what keeps both pairs feasible
    let c13_des = 0.5 * (0.5 * fin(w[0]) - delta);
    let c13 = clampf(c13_des, lo13.max(lo24 - delta), hi13.min(hi24 - delta));
    sat |= (c13 - c13_des).abs() > 1e-12 * (1.0 + c13_des.abs());
    let c24 = c13 + delta;
    let u = Input::new(
        clampf(c13 - d13, fmin, fmax),
        clampf(c24 - d24, fmin, fmax),
        clampf(c13 + d13, fmin, fmax),
        clampf(c24 + d24, fmin, fmax),
    );
    (u, sat)
}

#[cfg(test)]
mod tests {
    use super::*;
    use quad_dyn::{Quadrotor, RotorLimits};

    #[test]
    fn allocation_reproduces_feasible_wrench() {
        let p = Params::default();
        let model = Quadrotor::new(p).unwrap();
        let lim = RotorLimits::default();
        let (lo, hi) = (lim.thrust_min(&p), lim.thrust_max(&p));
        let w = Vector4::new(5.0, 0.05, -0.08, 0.1);
        let (u, sat) = allocate(&p, lo, hi, &w);
        assert!(!sat);
        assert!((model.mixer().wrench(&u) - w).norm() < 1e-12);
    }

    #[test]
    fn allocation_keeps_roll_pitch_then_yaw() {
        let p = Params::default();
        let model = Quadrotor::new(p).unwrap();
        let lim = RotorLimits::default();
        let (lo, hi) = (lim.thrust_min(&p), lim.thrust_max(&p));
        // huge yaw demand: roll and pitch survive, yaw is reduced to its maximum
        let w = Vector4::new(6.0, 0.1, -0.1, 50.0);
        let (u, sat) = allocate(&p, lo, hi, &w);
        assert!(sat);
        assert!(u.iter().all(|f| *f >= lo && *f <= hi));
        let got = model.mixer().wrench(&u);
        assert!((got[1] - w[1]).abs() < 1e-12 && (got[2] - w[2]).abs() < 1e-12);
        assert!(got[3] > 0.0 && got[3] < w[3]);
        // maximum thrust demand with a small yaw demand: yaw kept exactly, thrust reduced
        let w = Vector4::new(100.0, 0.1, -0.1, -0.2);
        let (u, sat) = allocate(&p, lo, hi, &w);
        assert!(sat);
        let got = model.mixer().wrench(&u);
        assert!((got.fixed_rows::<3>(1) - w.fixed_rows::<3>(1)).norm() < 1e-12);
        assert!(got[0] < w[0] && got[0] > 2.5 * p.mass * p.g);
        // non-finite wrench still gives finite thrusts within limits
        let (u, sat) = allocate(&p, lo, hi, &Vector4::new(f64::NAN, 0.0, f64::INFINITY, 0.0));
        assert!(sat);
        assert!(u.iter().all(|f| f.is_finite() && *f >= lo && *f <= hi));
    }
}
