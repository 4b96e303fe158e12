//! `rank`: return weights from the returns' ranks only (fitness shaping, as in CMA-ES):
//! the i-th best of n episodes gets max(0, ln(n/2 + 1/2) - ln i), so the better half
//! shares the weight and the scale of the returns does not matter.

use gpstps::prelude::*;

/// Rank-based weights; no settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields)]
pub struct Rank {}

gpstps::register!(Transform Rank as "rank":
    "the better half of the batch weighted by ln(n/2 + 1/2) - ln(rank): only the ranks of the returns count";
    example = Rank::default());

#[typetag::serde(name = "rank")]
impl ReturnTransform for Rank {
    fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError> {
        let n = returns.len();
        let mut order: Vec<usize> = (0..n).collect();
        // Best first; equal returns keep their order so that the weights are deterministic.
        order.sort_by(|&a, &b| returns[b].total_cmp(&returns[a]).then(a.cmp(&b)));
        let top = (n as f64 / 2.0 + 0.5).ln();
        let mut w = vec![0.0; n];
        for (rank, &i) in order.iter().enumerate() {
            w[i] = (top - ((rank + 1) as f64).ln()).max(0.0);
        }
        Ok((w, None))
    }
}
