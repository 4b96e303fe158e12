//! Replay of earlier batches: off, 1 (shipped), 3.
//! `cargo run --release --example ablation_replay`

use gpstps::ablation::{crane_ablation, Variant};
use toml::Value;

fn main() -> anyhow::Result<()> {
    let variants: Vec<Variant> = [(0, "off"), (1, "1 batch (shipped)"), (3, "3 batches")]
        .iter()
        .map(|&(k, name)| {
            Variant::new(
                &format!("replay {name}"),
                &[("methods.0.learner.replay_batches", Value::Integer(k))],
            )
        })
        .collect();
    crane_ablation("Replay", &variants)
}
