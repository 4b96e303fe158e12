//! Number of pseudo-inputs M in 3, 5 (paper), 10, 20 on the crane.
//! `cargo run --release --example ablation_inducing`

use gpstps::ablation::{crane_ablation, Variant};
use toml::Value;

fn main() -> anyhow::Result<()> {
    let variants: Vec<Variant> = [3, 5, 10, 20]
        .iter()
        .map(|&m| {
            Variant::new(
                &format!("M = {m}"),
                &[
                    ("methods.0.action.gp.inducing_points", Value::Integer(m)),
                    ("methods.0.duration.gp.inducing_points", Value::Integer(m)),
                ],
            )
        })
        .collect();
    crane_ablation("Pseudo-inputs", &variants)
}
