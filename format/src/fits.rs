//! How the GP fits of a run ended: the counts that iteration records, the manifest and the
//! summary carry beside the fallbacks.

use serde::{Deserialize, Serialize};

/// How one fit's optimiser stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStop {
    /// The stopping rule held (a tolerance on the gradient or on the change of the
    /// objective): the fit has converged.
    Converged,
    /// The iteration budget (`max_iters`) ran out first.
    MaxIters,
    /// The line search could not find a better point (and no restart was left or useful).
    LineSearch,
}

/// GP fits counted by how they stopped, and the bound evaluations they took. Fits that fell
/// back (kept the previous model) are not among them: they are counted as fallbacks.
///
/// Every field reads as 0 when absent, so that records written before these counts existed
/// still read.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct FitOutcomes {
    /// Fits whose stopping rule held.
    pub converged: u64,
    /// Fits stopped at `max_iters`.
    pub max_iters: u64,
    /// Fits stopped by the line search.
    pub line_search: u64,
    /// Bound evaluations (value and gradient together) of all these fits.
    pub evaluations: u64,
    /// Fits that ended with a bounded hyperparameter (a lengthscale, the kernel variance) at
    /// one of its bounds or beyond: the data pull it past what the bounds allow.
    pub at_bound: u64,
}

impl FitOutcomes {
    /// The counts of one fit that stopped as `stop` after `evaluations` evaluations, with a
    /// hyperparameter at a bound or not.
    pub fn one(stop: FitStop, evaluations: u64, at_bound: bool) -> Self {
        let mut out = FitOutcomes {
            evaluations,
            at_bound: u64::from(at_bound),
            ..FitOutcomes::default()
        };
        match stop {
            FitStop::Converged => out.converged = 1,
            FitStop::MaxIters => out.max_iters = 1,
            FitStop::LineSearch => out.line_search = 1,
        }
        out
    }

    /// Add `other`'s counts to these.
    pub fn add(&mut self, other: &FitOutcomes) {
        self.converged += other.converged;
        self.max_iters += other.max_iters;
        self.line_search += other.line_search;
        self.evaluations += other.evaluations;
        self.at_bound += other.at_bound;
    }

    /// Fits counted.
    pub fn fits(&self) -> u64 {
        self.converged + self.max_iters + self.line_search
    }

    /// Whether no fit is counted (and so no evaluation).
    pub fn is_empty(&self) -> bool {
        *self == FitOutcomes::default()
    }

    /// Mean evaluations per fit (`None` without fits).
    pub fn evaluations_per_fit(&self) -> Option<f64> {
        let fits = self.fits();
        (fits > 0).then(|| self.evaluations as f64 / fits as f64)
    }

    /// Mean evaluations per fit as a table cell: one decimal, `-` without fits.
    pub fn evaluations_per_fit_text(&self) -> String {
        self.evaluations_per_fit()
            .map_or_else(|| "-".to_string(), |e| format!("{e:.1}"))
    }

    /// Whether more than half of the fits stopped at `max_iters`: their budget, not the
    /// stopping rule, ended them.
    pub fn mostly_at_max_iters(&self) -> bool {
        2 * self.max_iters > self.fits()
    }
}

/// Fits that ended with a bounded parameter at its lower and at its upper bound (or
/// beyond, within a small margin).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct SideCounts {
    /// At the lower bound.
    pub low: u64,
    /// At the upper bound.
    pub high: u64,
}

impl SideCounts {
    /// Whether neither side is counted.
    pub fn is_zero(&self) -> bool {
        self.low == 0 && self.high == 0
    }

    fn add(&mut self, other: &SideCounts) {
        self.low += other.low;
        self.high += other.high;
    }
}

/// Which bounded hyperparameters of a GP's fits ended at a bound, and at which side: the
/// kernel variance, and the lengthscale of each input (an isotropic kernel's one lengthscale
/// is input 0's). What a fit's `at_bound` count says in one number, per parameter, so that
/// a diagnosis can name the setting to change.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct BoundHits {
    /// The kernel variance.
    #[serde(skip_serializing_if = "SideCounts::is_zero")]
    pub variance: SideCounts,
    /// Each input's lengthscale, by input index (empty when none was at a bound).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub lengthscales: Vec<SideCounts>,
}

impl BoundHits {
    /// Whether nothing is counted.
    pub fn is_empty(&self) -> bool {
        self.variance.is_zero() && self.lengthscales.iter().all(SideCounts::is_zero)
    }

    /// Count input `input`'s lengthscale at its lower (`high = false`) or upper bound.
    pub fn lengthscale_at(&mut self, input: usize, high: bool) {
        if self.lengthscales.len() <= input {
            self.lengthscales.resize(input + 1, SideCounts::default());
        }
        let side = &mut self.lengthscales[input];
        if high {
            side.high += 1;
        } else {
            side.low += 1;
        }
    }

    /// Count the kernel variance at its lower (`high = false`) or upper bound.
    pub fn variance_at(&mut self, high: bool) {
        if high {
            self.variance.high += 1;
        } else {
            self.variance.low += 1;
        }
    }

    /// Add `other`'s counts to these, input by input.
    pub fn add(&mut self, other: &BoundHits) {
        self.variance.add(&other.variance);
        if self.lengthscales.len() < other.lengthscales.len() {
            self.lengthscales
                .resize(other.lengthscales.len(), SideCounts::default());
        }
        for (mine, theirs) in self.lengthscales.iter_mut().zip(&other.lengthscales) {
            mine.add(theirs);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_add_and_read_leniently() {
        let mut total = FitOutcomes::one(FitStop::Converged, 12, false);
        total.add(&FitOutcomes::one(FitStop::MaxIters, 110, true));
        total.add(&FitOutcomes::one(FitStop::MaxIters, 105, false));
        total.add(&FitOutcomes::one(FitStop::LineSearch, 7, false));
        assert_eq!(
            total,
            FitOutcomes {
                converged: 1,
                max_iters: 2,
                line_search: 1,
                evaluations: 234,
                at_bound: 1,
            }
        );
        assert_eq!(total.fits(), 4);
        assert_eq!(total.evaluations_per_fit(), Some(58.5));
        assert!(!total.mostly_at_max_iters(), "2 of 4 is not more than half");
        total.add(&FitOutcomes::one(FitStop::MaxIters, 100, false));
        assert!(total.mostly_at_max_iters());
        assert_eq!(FitOutcomes::default().evaluations_per_fit(), None);
        assert_eq!(total.evaluations_per_fit_text(), "66.8");
        assert_eq!(FitOutcomes::default().evaluations_per_fit_text(), "-");
        assert!(!FitOutcomes::default().mostly_at_max_iters());
        let old: FitOutcomes = serde_json::from_str("{}").unwrap();
        assert!(old.is_empty());
        let text = serde_json::to_string(&FitStop::MaxIters).unwrap();
        assert_eq!(text, "\"max_iters\"");
    }

    #[test]
    fn bound_hits_add_input_by_input() {
        let mut a = BoundHits::default();
        assert!(a.is_empty());
        assert_eq!(serde_json::to_string(&a).unwrap(), "{}");
        a.lengthscale_at(2, true);
        a.variance_at(false);
        let mut b = BoundHits::default();
        b.lengthscale_at(0, false);
        b.lengthscale_at(2, true);
        a.add(&b);
        assert_eq!(
            a.lengthscales,
            vec![
                SideCounts { low: 1, high: 0 },
                SideCounts::default(),
                SideCounts { low: 0, high: 2 }
            ]
        );
        assert_eq!(a.variance, SideCounts { low: 1, high: 0 });
        let text = serde_json::to_string(&a).unwrap();
        assert_eq!(serde_json::from_str::<BoundHits>(&text).unwrap(), a);
        assert!(serde_json::from_str::<BoundHits>("{}").unwrap().is_empty());
    }
}
