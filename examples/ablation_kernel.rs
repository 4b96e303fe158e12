//! SE-ARD against Matern-5/2 ARD kernels (both policies) on the crane.
//! `cargo run --release --example ablation_kernel`

use gpstps::ablation::{crane_ablation, Variant};
use toml::Value;

fn main() -> anyhow::Result<()> {
    let kind = |k: &str| Value::String(k.into());
    crane_ablation(
        "Kernel",
        &[
            Variant::new("SE-ARD (shipped)", &[]),
            Variant::new(
                "Matern-5/2 ARD",
                &[
                    ("methods.0.action.gp.kernel.type", kind("matern52_ard")),
                    ("methods.0.duration.gp.kernel.type", kind("matern52_ard")),
                ],
            ),
        ],
    )
}
