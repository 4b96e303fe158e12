//! The paper's robot-experiment table on the simulated crane bucket (`type = "crane-bucket"`,
//! docs/tasks.md, "The crane bucket"): for paper-like and magnet-like garbage, learn GPSTPS from
//! `experiments/bucket-{paper,magnet}.toml`, then compare over 20 executions (the same 20
//! episode seeds for both: paired)
//!
//! * the INITIAL policy "grasp when the weight is 0, scatter otherwise" with fixed durations
//!   (grasp 2 ticks, scatter 3 ticks), and
//! * the LEARNED greedy policy (action mode, rounded mean duration),
//!
//! on the RMS of the weight sequence against the ideal line, the execution time and the
//! return (mean ± std, paired t-test p-values), plus the learned grasp duration at weight 0.
//!
//! Run: `cargo run --release --example bucket_table`

use gpstps::analysis::paired_t_test;
use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use gpstps::core::{Action, Agent, Environment, TickContext};
use gpstps::envs::bucket::{Bucket, BucketSpec};
use gpstps::envs::{GRASP, SCATTER};
use std::sync::Arc;
use std::time::Instant;

const EXECUTIONS: u64 = 20;
const INITIAL_GRASP: u32 = 2;
const INITIAL_SCATTER: u32 = 3;

/// A decision rule: (action, duration) from the observation.
trait Controller {
    fn decide(&self, obs: &[f64]) -> (usize, u32);
}

/// The paper's initial policy: grasp when the weight is 0, scatter otherwise.
struct Initial;
impl Controller for Initial {
    fn decide(&self, obs: &[f64]) -> (usize, u32) {
        if obs[0] <= 0.0 {
            (GRASP, INITIAL_GRASP)
        } else {
            (SCATTER, INITIAL_SCATTER)
        }
    }
}

/// A learned agent, greedy.
struct Greedy<'a>(&'a Agent);
impl Controller for Greedy<'_> {
    fn decide(&self, obs: &[f64]) -> (usize, u32) {
        let a = self.0.action.mode(obs).unwrap();
        let tau = self.0.duration.mode(obs, &a).unwrap();
        (a.index().expect("discrete action"), tau)
    }
}

struct Execution {
    rms: f64,
    seconds: f64,
    ret: f64,
}

/// One execution of `ctl` on the bucket reset with `seed` (mirrors the engine's gating).
fn execute(env: &mut Bucket, ctl: &dyn Controller, seed: u64, tau_max: u32) -> Execution {
    let mut obs = env.reset(seed);
    let mut ret = 0.0;
    let mut tick = 0;
    'episode: loop {
        let (a, tau) = ctl.decide(&obs);
        let tau = tau.clamp(1, tau_max);
        for k in 0..tau {
            let ctx = TickContext {
                tick,
                starts_segment: k == 0,
                remaining: tau - k,
                segment_duration: tau,
            };
            tick += 1;
            let st = env.step(&Action::Discrete(a), &ctx).expect("bucket step");
            ret += st.reward;
            obs = st.observation;
            if st.terminated || st.truncated {
                break 'episode;
            }
        }
    }
    Execution {
        rms: env.rms(),
        seconds: env.elapsed_seconds(),
        ret,
    }
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

fn main() -> anyhow::Result<()> {
    gpstps::link_all();
    let root = env!("CARGO_MANIFEST_DIR");
    println!(
        "Simulated crane bucket: initial policy (grasp {INITIAL_GRASP} at weight 0, scatter \
         {INITIAL_SCATTER} otherwise) vs learned GPSTPS (greedy), {EXECUTIONS} paired executions\n"
    );
    println!(
        "{:<7} {:<8} {:>19} {:>17} {:>17} {:>14}",
        "garbage", "policy", "RMS [kg]", "time [s]", "return", "grasp tau(0)"
    );
    let mut summary = Vec::new();
    for kind in ["paper", "magnet"] {
        let path = format!("{root}/experiments/bucket-{kind}.toml");
        let text = std::fs::read_to_string(&path)?;
        let cfg = ExperimentConfig::from_toml(&text)?;
        let started = Instant::now();
        let results = run_experiment(&cfg, Arc::new(NoObserver))?;
        let learn_secs = started.elapsed().as_secs_f64();
        if let Some(f) = results.failures.first() {
            anyhow::bail!("{kind}: run failed: {}", f.error);
        }
        let run = &results.runs[0];
        let agent = &run.agent;
        let spec: BucketSpec = toml::from_str(&format!("garbage = \"{kind}\""))?;
        let mut env = spec.build()?;
        let seeds: Vec<u64> = (0..EXECUTIONS).map(|i| 1_000 + i).collect();
        let init: Vec<Execution> = seeds
            .iter()
            .map(|&s| execute(&mut env, &Initial, s, cfg.tau_max))
            .collect();
        let learned: Vec<Execution> = seeds
            .iter()
            .map(|&s| execute(&mut env, &Greedy(agent), s, cfg.tau_max))
            .collect();
        let col = |v: &[Execution], f: fn(&Execution) -> f64| v.iter().map(f).collect::<Vec<_>>();
        let zero = [0.0];
        let grasp = Action::Discrete(GRASP);
        let tau0_mean = agent.duration.mean(&zero, &grasp).unwrap();
        let tau0 = agent.duration.mode(&zero, &grasp).unwrap();
        let a0 = agent.action.mode(&zero).unwrap().index().unwrap_or(99);
        let mut p = Vec::new();
        for (name, ex, tau_text) in [
            ("initial", &init, format!("{INITIAL_GRASP}")),
            ("learned", &learned, format!("{tau0} ({tau0_mean:.2})")),
        ] {
            let (rm, rs) = mean_std(&col(ex, |e| e.rms));
            let (tm, ts) = mean_std(&col(ex, |e| e.seconds));
            let (gm, gs) = mean_std(&col(ex, |e| e.ret));
            println!(
                "{kind:<7} {name:<8} {rm:>9.4} ± {rs:<7.4} {tm:>7.1} ± {ts:<7.1} {gm:>7.4} ± {gs:<7.4} {tau_text:>14}"
            );
        }
        for (what, f) in [
            ("RMS", (|e: &Execution| e.rms) as fn(&Execution) -> f64),
            ("time", |e| e.seconds),
            ("return", |e| e.ret),
        ] {
            let t = paired_t_test(&col(&learned, f), &col(&init, f));
            p.push(format!(
                "{what} p = {}",
                t.map(|t| format!("{:.3e}", t.p_value))
                    .unwrap_or_else(|| "n/a".into())
            ));
        }
        println!(
            "{kind:<7} paired t-test (learned vs initial): {}",
            p.join(", ")
        );
        println!(
            "{kind:<7} learning: {} iterations x {} episodes in {learn_secs:.1} s; greedy action at \
             weight 0: {}; final greedy eval return {:.4}",
            cfg.iterations,
            cfg.episodes_per_iteration,
            if a0 == GRASP { "grasp" } else { "scatter" },
            run.eval_greedy.mean_return
        );
        let row: Vec<String> = [0.0, 0.02, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
            .iter()
            .map(|&w| {
                let o = [w];
                let a = agent.action.mode(&o).unwrap();
                let p1 = agent
                    .action
                    .probabilities(&o)
                    .unwrap()
                    .map_or(f64::NAN, |p| p[1]);
                format!(
                    "{w}: P(sc) {p1:.2} tau {}",
                    agent.duration.mode(&o, &a).unwrap()
                )
            })
            .collect();
        println!(
            "{kind:<7} learned policy by weight [kg]: {}\n",
            row.join("; ")
        );
        summary.push((kind, tau0, tau0_mean));
    }
    let (paper, magnet) = (summary[0], summary[1]);
    println!(
        "learned grasp duration at weight 0: paper {} ({:.2}), magnet {} ({:.2}) -> {}",
        paper.1,
        paper.2,
        magnet.1,
        magnet.2,
        if magnet.2 > paper.2 {
            "longer for magnet, as designed"
        } else {
            "NOT longer for magnet"
        }
    );
    Ok(())
}
