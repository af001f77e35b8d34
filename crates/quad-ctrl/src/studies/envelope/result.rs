//! The study's result ([`EnvelopeResult`]) and its rates per kind of start
//! ([`KindSummary`]).

use super::outcome::Outcome;
#[cfg(doc)]
use super::start::starts;
use super::start::StartKind;

/// Per-kind counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindSummary {
    /// Kind.
    pub kind: StartKind,
    /// Starts of this kind, excluded ones included.
    pub starts: usize,
    /// Excluded by the rule.
    pub excluded: usize,
    /// Recovered.
    pub recovered: usize,
}

impl KindSummary {
    /// Recovered share of the starts that were not excluded (1 when there are none).
    pub fn rate(&self) -> f64 {
        let n = self.starts - self.excluded;
        if n == 0 {
            1.0
        } else {
            self.recovered as f64 / n as f64
        }
    }
}

/// The study's result.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeResult {
    /// Controller name.
    pub controller: String,
    /// One outcome per start, in the order of [`starts`].
    pub outcomes: Vec<Outcome>,
}

impl EnvelopeResult {
    /// Counts per kind of start (kinds with no start left out).
    pub fn summary(&self) -> Vec<KindSummary> {
        StartKind::ALL
            .iter()
            .filter_map(|&kind| {
                let of: Vec<&Outcome> = self
                    .outcomes
                    .iter()
                    .filter(|o| o.start.kind == kind)
                    .collect();
                (!of.is_empty()).then(|| KindSummary {
                    kind,
                    starts: of.len(),
                    excluded: of.iter().filter(|o| o.excluded).count(),
                    recovered: of.iter().filter(|o| o.recovered && !o.excluded).count(),
                })
            })
            .collect()
    }

    /// Recovered share of every start that was not excluded.
    pub fn rate(&self) -> f64 {
        let judged: Vec<&Outcome> = self.outcomes.iter().filter(|o| !o.excluded).collect();
        if judged.is_empty() {
            1.0
        } else {
            judged.iter().filter(|o| o.recovered).count() as f64 / judged.len() as f64
        }
    }
}
