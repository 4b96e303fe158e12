//! pi_tau(tau | s) (the paper) against pi_tau(tau | s, a) (its Discussion) on the crane.
//! `cargo run --release --example ablation_factorisation` (SEEDS=N to change the seed count)

use gpstps::ablation::{crane_ablation, Variant};
use toml::Value;

fn main() -> anyhow::Result<()> {
    let input = |v: &str| Value::String(v.into());
    crane_ablation(
        "Duration policy factorisation",
        &[
            Variant::new(
                "pi_tau(tau ; s, a) (shipped)",
                &[("methods.0.duration.input", input("state_action"))],
            ),
            Variant::new(
                "pi_tau(tau ; s) (paper)",
                &[("methods.0.duration.input", input("state"))],
            ),
        ],
    )
}
