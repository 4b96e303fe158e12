//! Monte-Carlo reference figures of the crane task (docs/tasks.md, "Reference figures").
//!
//! Evaluates, per setting, the threshold rules "grasp for g ticks if s < th, else scatter
//! for ceil(s) ticks" (g in 1..=6) and the fixed-duration rules "one duration d for both
//! actions, grasp if s < th else scatter" (d in 1..=6) over a grid of thresholds, with common
//! random numbers across rules, then re-evaluates each best rule on fresh seeds.
//!
//! ```text
//! cargo run --release -p gpstps-envs --example crane_reference [episodes] [eval_episodes]
//! ```

use gpstps_core::{EnvError, Environment};
use gpstps_envs::{fixed_duration_rule, mean_return, threshold_rule, CraneSpec};

const TAU_MAX: u32 = 6;
const SAFETY_TICKS: usize = 1_000;

fn thresholds() -> Vec<f64> {
    (0..=32).map(|i| f64::from(i) * 0.25).collect()
}

/// Best threshold and its (search) mean return, for a rule family at one duration.
fn best_threshold<R, F>(
    env: &mut dyn Environment,
    episodes: u64,
    make_rule: &F,
    duration: u32,
) -> Result<(f64, f64), EnvError>
where
    F: Fn(u32, f64) -> R,
    R: Fn(&[f64]) -> (gpstps_core::Action, u32),
{
    let mut best = (f64::NAN, f64::NEG_INFINITY);
    for th in thresholds() {
        let j = mean_return(
            env,
            0..episodes,
            TAU_MAX,
            SAFETY_TICKS,
            make_rule(duration, th),
        )?;
        if j > best.1 {
            best = (th, j);
        }
    }
    Ok(best)
}

fn report(setting: u32, episodes: u64, eval: u64) -> Result<String, EnvError> {
    let spec = CraneSpec::setting(setting);
    let mut env = spec.build()?;
    let mut out = format!(
        "setting {setting}: {}\n",
        gpstps_core::EnvSpec::describe(&spec)
    );
    let fresh = 1_000_000_000..1_000_000_000 + eval;
    for (family, fixed) in [
        ("threshold (grasp g, scatter ceil(s))", false),
        ("fixed duration d", true),
    ] {
        out.push_str(&format!("  {family}:\n"));
        let mut overall = (0, f64::NAN, f64::NEG_INFINITY);
        for d in 1..=TAU_MAX {
            let (th, _) = if fixed {
                best_threshold(&mut env, episodes, &fixed_duration_rule, d)?
            } else {
                best_threshold(&mut env, episodes, &threshold_rule, d)?
            };
            let j = if fixed {
                mean_return(
                    &mut env,
                    fresh.clone(),
                    TAU_MAX,
                    SAFETY_TICKS,
                    fixed_duration_rule(d, th),
                )?
            } else {
                mean_return(
                    &mut env,
                    fresh.clone(),
                    TAU_MAX,
                    SAFETY_TICKS,
                    threshold_rule(d, th),
                )?
            };
            out.push_str(&format!("    d = {d}: best th = {th:4.2}, E[R] = {j:.3}\n"));
            if j > overall.2 {
                overall = (d, th, j);
            }
        }
        out.push_str(&format!(
            "    best: d = {}, th = {:.2}, E[R] = {:.3}\n",
            overall.0, overall.1, overall.2
        ));
    }
    Ok(out)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let episodes: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let eval: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(100_000);
    println!(
        "{episodes} episodes per rule in the threshold search, {eval} fresh episodes per best rule"
    );
    let results: Vec<Result<String, EnvError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = [1, 2]
            .into_iter()
            .map(|setting| scope.spawn(move || report(setting, episodes, eval)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(EnvError::Other("worker panicked".into())))
            })
            .collect()
    });
    for r in results {
        match r {
            Ok(text) => print!("{text}"),
            Err(e) => {
                eprintln!("error: {e}");
                std::process::exit(1);
            }
        }
    }
}
