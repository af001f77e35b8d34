//! Flying the study: one start and its nominal run ([`fly`]), the whole study
//! ([`envelope`]) or a range of its starts ([`envelope_range`]), on rayon threads.

use super::outcome::{excluded, judge, Outcome};
use super::result::EnvelopeResult;
use super::settings::EnvelopeSettings;
use super::start::{corner, start_count, starts, Start, StartKind};
use crate::error::CtrlError;
use crate::factory::{build, ControllerKind, ControllerSpec, FactoryError, Setup};
use crate::sim::{simulate_with, Cancel};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Fly one start and its nominal run with controller `name` and judge it.
pub fn fly(
    name: &str,
    s: &EnvelopeSettings,
    start: &Start,
    cancel: &Cancel,
) -> Result<Outcome, FactoryError> {
    let kind = ControllerKind::from_name(name)?;
    let sc = s.scenario(start);
    let setup = Setup::from_scenario(&sc);
    let spec = ControllerSpec::parse(kind, &setup, s.options.clone())?;
    let max_tilt = spec.max_tilt().unwrap_or(core::f64::consts::FRAC_PI_2);
    let mut ctrl = spec.build(&setup)?;
    let run = simulate_with(ctrl.as_mut(), &sc, cancel)?;
    let nominal_sc = s.scenario(&s.nominal(start));
    let mut nominal_ctrl = build(name, &Setup::from_scenario(&nominal_sc), s.options.clone())?;
    let nominal = simulate_with(nominal_ctrl.as_mut(), &nominal_sc, cancel)?;
    Ok(judge(
        s,
        start,
        &run,
        &nominal,
        max_tilt,
        excluded(s, start, spec.vz_max()),
    ))
}

/// Run the study for controller `name` on `workers` threads (`None`: one per core),
/// stopping with [`CtrlError::Interrupted`] when `cancel` is raised.
pub fn envelope(
    name: &str,
    s: &EnvelopeSettings,
    workers: Option<usize>,
    cancel: &Cancel,
) -> Result<EnvelopeResult, FactoryError> {
    envelope_range(
        name,
        s,
        0..start_count(s),
        workers,
        cancel,
        &AtomicUsize::new(0),
    )
}

/// [`envelope`] for the starts `range` of [`starts`] only (a batch of a study split
/// across processes or machines), counting the finished starts in `done`.
///
/// A start's two flights depend only on the settings and the start itself (every run
/// uses the study's seed), so the outcomes of consecutive ranges, concatenated, are those
/// of the whole study bit for bit, whatever the split. The controller is checked even for
/// an empty range.
pub fn envelope_range(
    name: &str,
    s: &EnvelopeSettings,
    range: Range<usize>,
    workers: Option<usize>,
    cancel: &Cancel,
    done: &AtomicUsize,
) -> Result<EnvelopeResult, FactoryError> {
    s.validate()?;
    if range.start > range.end || range.end > start_count(s) {
        return Err(CtrlError::InvalidSetting {
            name: "range",
            reason: "must lie within the study's starts",
        }
        .into());
    }
    // a bad controller name or option fails once, before any flight
    ControllerSpec::parse(
        ControllerKind::from_name(name)?,
        &Setup::from_scenario(&s.scenario(&corner(s, StartKind::Yawed))),
        s.options.clone(),
    )?
    .validate()?;
    let all = starts(s);
    let work = || {
        all[range.clone()]
            .par_iter()
            .map(|st| {
                let o = fly(name, s, st, cancel);
                done.fetch_add(1, Ordering::Relaxed);
                o
            })
            .collect::<Result<Vec<_>, _>>()
    };
    let outcomes = crate::studies::on_workers(workers, work)?;
    Ok(EnvelopeResult {
        controller: name.to_string(),
        outcomes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_concatenate_to_the_whole_study() {
        let s = EnvelopeSettings {
            starts: 3,
            duration: 3.0,
            settle_window: 1.0,
            ..Default::default()
        };
        let n = start_count(&s);
        assert_eq!(n, starts(&s).len());
        let whole = envelope("lqr", &s, Some(2), &Cancel::never()).unwrap();
        let done = AtomicUsize::new(0);
        let mut parts = Vec::new();
        for r in [0..4, 4..4, 4..n] {
            parts.extend(
                envelope_range("lqr", &s, r, Some(1), &Cancel::never(), &done)
                    .unwrap()
                    .outcomes,
            );
        }
        assert_eq!(parts, whole.outcomes);
        assert_eq!(done.load(Ordering::Relaxed), n);
        let out = envelope_range("lqr", &s, 0..n + 1, None, &Cancel::never(), &done);
        assert!(out.is_err());
        // the controller is checked on an empty range too
        assert!(envelope_range("pid", &s, 0..0, None, &Cancel::never(), &done).is_err());
    }
}
