//! How noisy is one seed's greedy evaluation on crane setting 2? The shipped configs
//! evaluate each final policy on 200 episodes; this measures the spread of such a
//! 200-episode mean for the two best hand-made rules of docs/tasks.md ("Reference
//! figures"), over many disjoint blocks of episodes, and how often a block reaches 90% of
//! the reference (1.44), the bar of the learning goal.
//!
//! ```text
//! cargo run --release -p gpstps-envs --example crane_eval_noise [blocks] [episodes_per_block]
//! ```

use gpstps_envs::{mean_return, threshold_rule, CraneSpec};

const TAU_MAX: u32 = 6;
const SAFETY_TICKS: usize = 1_000;
const BAR: f64 = 1.44;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let blocks = args.first().copied().unwrap_or(2_000);
    let per_block = args.get(1).copied().unwrap_or(200);
    if blocks < 2 || per_block == 0 {
        return Err("need at least 2 blocks of at least 1 episode".into());
    }
    let mut env = CraneSpec::setting(2).build()?;
    println!("crane setting 2, {blocks} blocks of {per_block} episodes each");
    for (label, grasp, threshold) in [
        ("grasp 2 ticks once (threshold 0.5)", 2, 0.5),
        ("grasp 1 tick while s < 2.25", 1, 2.25),
    ] {
        let mut means = Vec::with_capacity(blocks as usize);
        for b in 0..blocks {
            let first = 5_000_000 + b * per_block;
            means.push(mean_return(
                &mut env,
                first..first + per_block,
                TAU_MAX,
                SAFETY_TICKS,
                threshold_rule(grasp, threshold),
            )?);
        }
        let n = means.len() as f64;
        let mean = means.iter().sum::<f64>() / n;
        let sd = (means.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let at_bar = means.iter().filter(|&&x| x >= BAR).count();
        println!(
            "  {label}: mean {mean:.4}, standard deviation of a block mean {sd:.4}, blocks >= {BAR}: {at_bar} of {blocks}"
        );
    }
    Ok(())
}
