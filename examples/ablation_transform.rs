//! Return-weight transforms: REPS (shipped, epsilon 0.8 and 1.0), exponential, shift by the minimum.
//! `cargo run --release --example ablation_transform`

use gpstps::ablation::{crane_ablation, Variant};
use toml::Value;

fn main() -> anyhow::Result<()> {
    let t = |text: &str| -> Value {
        toml::from_str::<toml::Table>(&format!("t = {text}")).expect("valid")["t"].clone()
    };
    crane_ablation(
        "Return-weight transform",
        &[
            Variant::new("reps, epsilon 0.8 (shipped)", &[]),
            Variant::new(
                "reps, epsilon 1.0",
                &[(
                    "methods.0.learner.transform",
                    t(r#"{ type = "reps", epsilon = 1.0 }"#),
                )],
            ),
            Variant::new(
                "exponential, temperature 1",
                &[(
                    "methods.0.learner.transform",
                    t(r#"{ type = "exponential", temperature = 1.0 }"#),
                )],
            ),
            Variant::new(
                "exponential, temperature 0.5",
                &[(
                    "methods.0.learner.transform",
                    t(r#"{ type = "exponential", temperature = 0.5 }"#),
                )],
            ),
            Variant::new(
                "shift_min",
                &[(
                    "methods.0.learner.transform",
                    t(r#"{ type = "shift_min" }"#),
                )],
            ),
        ],
    )
}
