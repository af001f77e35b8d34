//! Ultimate-bound study (report sections 4.5 and 6.6), done with a well-posed `P`.
//!
//! The quadrotor hovers at a point under additive white Gaussian force noise of
//! standard deviation `sigma` (N per axis, a new sample every plant step). With the
//! error `e = x - x_ref` at the control instants, `V(e) = e^T P e` where `P` solves the
//! Lyapunov equation of the **closed-loop** linearization with `Q = I`.
//!
//! Erratum: the report takes `P` from "the linearized A" with `Q = I`; the open-loop
//! hover linearization has eigenvalues at 0 (positions, yaw are integrators), so
//! `A^T P + P A = -I` has no solution. The loop is sampled (zero-order hold at the
//! control period `T`), so the closed-loop linearization used here is the discrete one
//! `A_cl = Ad - Bd K`, where `K = -du/dx` is the controller's gain at hover (exact for
//! LQR; taken by finite differences of the controller's step for the others), and `P`
//! solves `A_cl^T P A_cl - P + I = 0`.
//!
//! The linear prediction: the noise held over each plant step `h` enters the sampled
//! model as `w_k = sum_j Ah^(n-1-j) Gh f_j` (`n = T / h`, `(Ah, Gh)` the ZOH model of the
//! force input at `h`), with covariance `Wd = sigma^2 sum_j Ah^j Gh Gh^T Ah^jT`. The stationary
//! covariance solves `S = A_cl S A_cl^T + Wd`, and `E[V] = trace(P S)`, which scales with
//! `sigma^2`. For controllers with internal state (NDI integrators, ANDI's filter) the static
//! gain ignores that state, so their prediction is approximate.

use crate::control::{Controller, Observation};
use crate::error::CtrlError;
use crate::factory::{build, FactoryError, Options, Setup};
use crate::linalg::lyapunov_discrete;
use crate::sim::{simulate_with, Cancel, Scenario, WindSpec};
use nalgebra::{SMatrix, Vector3};
use quad_dyn::{discretize, linearize_hover, AnyReference, Hover, MatA, Quadrotor, State, NU, NX};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Settings of an ultimate-bound sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundSettings {
    /// Hover point (m). Default (0, 0, 10).
    pub hover: Vector3<f64>,
    /// Run length per sigma (s). Default 60.
    pub duration: f64,
    /// Time discarded as the transient before the supremum and mean are taken (s). Default 5.
    pub settle: f64,
    /// Seed. Default 0.
    pub seed: u64,
    /// Controller options by name ([`crate::factory`]); the control period, limits and
    /// reference come from the hover scenario.
    pub options: Options,
}

impl Default for BoundSettings {
    fn default() -> Self {
        Self {
            hover: Vector3::new(0.0, 0.0, 10.0),
            duration: 60.0,
            settle: 5.0,
            seed: 0,
            options: Options::default(),
        }
    }
}

/// Result of a sweep: one entry per sigma.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundResult {
    /// Noise standard deviations (N).
    pub sigma: Vec<f64>,
    /// Supremum of `V` after the transient (the report's ultimate bound).
    pub bound: Vec<f64>,
    /// Mean of `V` after the transient.
    pub mean_v: Vec<f64>,
    /// Linear-theory prediction `trace(P S)` of the mean.
    pub predicted: Vec<f64>,
    /// The Lyapunov matrix `P` used.
    pub p: SMatrix<f64, NX, NX>,
    /// Closed-loop state matrix `A_cl` (sampled at the control period).
    pub a_cl: MatA,
}

/// Static gain `K = -du/dx` of a controller at a hover state, by central differences
/// on freshly reset copies of the controller (perfect observation, `last_input` hover).
fn controller_gain(
    ctrl: &mut dyn Controller,
    x_hover: &State,
    u_hover: &quad_dyn::Input,
) -> Result<SMatrix<f64, NU, NX>, CtrlError> {
    let mut k = SMatrix::<f64, NU, NX>::zeros();
    for j in 0..NX {
        let h = 1e-5;
        let mut xp = *x_hover;
        xp[j] += h;
        let mut xm = *x_hover;
        xm[j] -= h;
        ctrl.reset();
        let up = ctrl.step(0.0, &Observation::perfect(xp, *u_hover))?;
        ctrl.reset();
        let um = ctrl.step(0.0, &Observation::perfect(xm, *u_hover))?;
        k.set_column(j, &(-(up - um) / (2.0 * h)));
    }
    ctrl.reset();
    Ok(k)
}

/// What every sigma's run shares: the hover scenario, `P`, `A_cl` and `trace(P S)` per
/// unit sigma squared.
struct Prepared {
    base: Scenario,
    p: SMatrix<f64, NX, NX>,
    a_cl: MatA,
    tr_unit: f64,
}

/// Check the settings and the controller and do the linear analysis ([`Prepared`]): every
/// error of a sweep but a run's, before any run. A sweep split across processes calls
/// [`check`] first.
fn prepare(name: &str, settings: &BoundSettings) -> Result<Prepared, FactoryError> {
    if !(settings.settle.is_finite()
        && settings.settle >= 0.0
        && settings.settle < settings.duration)
    {
        return Err(CtrlError::InvalidSetting {
            name: "settle",
            reason: "must be finite, >= 0 and shorter than the duration",
        }
        .into());
    }
    let hover = AnyReference::Hover(Hover::new(settings.hover, 0.0)?);
    let mut base = Scenario::s1();
    base.reference = hover;
    base.duration = settings.duration;
    base.seed = settings.seed;
    base.x0 = quad_dyn::Reference::sample(&hover, 0.0).state();
    base.validate()?;
    let model = Quadrotor::new(base.params)?;
    let u_hover = model.hover_input();
    let tc = base.control_dt();
    let h = base.plant_dt;
    let n_sub = base.substeps()?;

    // closed-loop linearization
    let mut probe = build(name, &Setup::from_scenario(&base), settings.options.clone())?;
    let k = controller_gain(probe.as_mut(), &base.x0, &u_hover)?;
    let (a, b) = linearize_hover(&model, 0.0);
    let (ad, bd) = discretize(&a, &b, tc)?;
    let a_cl = ad - bd * k;
    // The bound needs an asymptotically stable closed loop: a Lyapunov equation with a
    // unique positive definite solution. Otherwise (an eigenvalue on or outside the unit
    // circle; for example ANDI on the report's measurement set, whose first command does
    // not depend on position) the request has no answer: a setting error, not a failure.
    const NOT_STABLE: CtrlError = CtrlError::InvalidSetting {
        name: "controller",
        reason: "its closed-loop linearization at hover is not asymptotically stable \
                 (an eigenvalue on or outside the unit circle), so there is no ultimate \
                 bound (ANDI on the report's measurement set does not see position)",
    };
    let p =
        lyapunov_discrete(&a_cl, &SMatrix::<f64, NX, NX>::identity()).map_err(|_| NOT_STABLE)?;
    if p.cholesky().is_none() {
        return Err(NOT_STABLE.into());
    }
    // force input matrix G = dx'/dF = [0; I/m; 0; 0]
    let mut g = SMatrix::<f64, NX, 3>::zeros();
    for i in 0..3 {
        g[(3 + i, i)] = 1.0 / base.params.mass;
    }
    let (ah, gh) = discretize(&a, &g, h)?;
    let mut wd_unit = MatA::zeros();
    let mut phi = MatA::identity();
    for _ in 0..n_sub {
        let col = phi * gh;
        wd_unit += col * col.transpose();
        phi = ah * phi;
    }
    // S = A_cl S A_cl^T + Wd  <=>  (A_cl^T)^T S A_cl^T - S + Wd = 0
    let s_unit = lyapunov_discrete(&a_cl.transpose(), &wd_unit)?;
    let tr_unit = (p * s_unit).trace();

    Ok(Prepared {
        base,
        p,
        a_cl,
        tr_unit,
    })
}

/// Check the settings and the controller of a sweep (every error but a run's) without
/// running it.
pub fn check(name: &str, settings: &BoundSettings) -> Result<(), FactoryError> {
    prepare(name, settings).map(|_| ())
}

/// Run the sweep for controller `name` (`"lqr" | "ndi" | "andi" | "mpc"`) over `sigmas` (N).
pub fn ultimate_bound(
    name: &str,
    sigmas: &[f64],
    settings: &BoundSettings,
) -> Result<BoundResult, FactoryError> {
    ultimate_bound_with(name, sigmas, settings, &Cancel::never())
}

/// [`ultimate_bound`], stopping with [`CtrlError::Interrupted`] when `cancel` is raised.
pub fn ultimate_bound_with(
    name: &str,
    sigmas: &[f64],
    settings: &BoundSettings,
    cancel: &Cancel,
) -> Result<BoundResult, FactoryError> {
    ultimate_bound_par(
        name,
        sigmas,
        settings,
        Some(1),
        cancel,
        &AtomicUsize::new(0),
    )
}

/// [`ultimate_bound_with`] with the sigmas run on `workers` threads (`None`: one per
/// core; `Some(1)`: one after the other on the calling thread), counting the finished
/// sigmas in `done`.
///
/// Every sigma's run uses the same seed and depends on nothing but its sigma and the
/// settings, so the result is the same bit for bit for any `workers`, and the sweeps
/// of consecutive slices of `sigmas`, concatenated, are the sweep of the whole list
/// (how a sweep is split across processes or machines).
pub fn ultimate_bound_par(
    name: &str,
    sigmas: &[f64],
    settings: &BoundSettings,
    workers: Option<usize>,
    cancel: &Cancel,
    done: &AtomicUsize,
) -> Result<BoundResult, FactoryError> {
    if sigmas.is_empty() {
        return Err(CtrlError::InvalidSetting {
            name: "sigmas",
            reason: "must not be empty",
        }
        .into());
    }
    if !sigmas.iter().all(|s| s.is_finite() && *s >= 0.0) {
        return Err(CtrlError::InvalidSetting {
            name: "sigmas",
            reason: "every sigma must be finite and >= 0",
        }
        .into());
    }
    let Prepared {
        base,
        p,
        a_cl,
        tr_unit,
    } = prepare(name, settings)?;
    let mut out = BoundResult {
        sigma: sigmas.to_vec(),
        bound: Vec::with_capacity(sigmas.len()),
        mean_v: Vec::with_capacity(sigmas.len()),
        predicted: Vec::with_capacity(sigmas.len()),
        p,
        a_cl,
    };
    let one = |sigma: f64| -> Result<(f64, f64), FactoryError> {
        let mut sc = base;
        sc.wind = WindSpec::Noise { sigma };
        let mut ctrl = build(name, &Setup::from_scenario(&sc), settings.options.clone())?;
        let res = simulate_with(ctrl.as_mut(), &sc, cancel)?;
        done.fetch_add(1, Ordering::Relaxed);
        if res.diverged {
            return Err(CtrlError::Numerical {
                what: "ultimate bound",
                reason: "closed loop diverged under noise",
            }
            .into());
        }
        let mut sup: f64 = 0.0;
        let mut sum = 0.0;
        let mut count = 0usize;
        for (t, x) in res.log.t.iter().zip(res.log.x.iter()) {
            if *t < settings.settle {
                continue;
            }
            let e = x - base.x0;
            let v = (e.transpose() * p * e)[0];
            sup = sup.max(v);
            sum += v;
            count += 1;
        }
        Ok((sup, sum / count.max(1) as f64))
    };
    let rows: Vec<(f64, f64)> = match workers {
        Some(1) => sigmas
            .iter()
            .map(|&sigma| one(sigma))
            .collect::<Result<_, _>>()?,
        _ => {
            let work = || {
                sigmas
                    .par_iter()
                    .map(|&sigma| one(sigma))
                    .collect::<Result<Vec<_>, _>>()
            };
            super::on_workers(workers, work)?
        }
    };
    for ((sup, mean), &sigma) in rows.into_iter().zip(sigmas) {
        out.bound.push(sup);
        out.mean_v.push(mean);
        out.predicted.push(tr_unit * sigma * sigma);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threads_and_slices_give_the_sequential_sweep() {
        let s = BoundSettings {
            duration: 3.0,
            settle: 1.0,
            ..Default::default()
        };
        let sigmas = [0.0, 0.03, 0.01];
        let seq = ultimate_bound_with("lqr", &sigmas, &s, &Cancel::never()).unwrap();
        let done = AtomicUsize::new(0);
        let par = ultimate_bound_par("lqr", &sigmas, &s, Some(3), &Cancel::never(), &done).unwrap();
        assert_eq!(par, seq);
        assert_eq!(done.load(Ordering::Relaxed), 3);
        let tail =
            ultimate_bound_par("lqr", &sigmas[1..], &s, None, &Cancel::never(), &done).unwrap();
        assert_eq!(tail.bound, seq.bound[1..]);
        assert_eq!(tail.mean_v, seq.mean_v[1..]);
        assert_eq!((tail.p, tail.a_cl), (seq.p, seq.a_cl));
    }
}
