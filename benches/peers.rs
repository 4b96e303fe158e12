//! The gpstps side of `scripts/peers/run.sh`: in-process timings on the harness's data files
//! (the `stps gp` JSON format), printed as one JSON object per line.
//!
//! `cargo bench --bench peers -- [--reps K] [--options JSON] [--bound FILE...] [--fit FILE...]
//! [--envs STEPS]`
//!
//! - `--bound`: the bound plus its full gradient, `K` timed calls after two warm-up calls, in
//!   rayon pools of 1 and 2 threads;
//! - `--options JSON`: the `FitOptions` of the `--fit` and `--serve` files after it (default:
//!   the defaults), e.g. `'{"positive_transform": "softplus"}'`;
//! - `--fit`: a fresh `fit_sparse_gp` from the file's values, one thread;
//! - `--serve FILE`: the objective `fit_sparse_gp` minimises on the file's
//!   problem, served for another optimiser: the start as `{"start": [...]}`, then for each
//!   line of stdin (a JSON array of free parameters) `{"cost": c, "grad": [...]}`, and at end
//!   of input `{"bound": F, "evaluations": n}` of the best point;
//! - `--envs`: `STEPS` random steps of each classic-control environment (the loop of
//!   `benches/envs.rs`).
//!
//! Without arguments (as under a plain `cargo bench`) it does nothing.

mod common;

use common::{pool, Lcg};
use gpstps_core::{Action, ActionSpace, EnvSpec, TickContext};
use gpstps_kernels::{Kernel, SquaredExponentialArd};
use gpstps_policies::inspect::InspectInput;
use gpstps_policies::optimise::FitObjective;
use gpstps_policies::{fit_sparse_gp, FitOptions, SparseGp, WeightedData, Workspace};
use ndarray::{Array1, Array2};
use std::io::BufRead;
use std::time::Instant;

fn load(path: &str) -> (SparseGp, WeightedData) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let inp: InspectInput = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    let d = inp.lengthscales.len();
    let rows = |v: &[Vec<f64>]| Array2::from_shape_fn((v.len(), d), |(i, j)| v[i][j]);
    let data = WeightedData::new(rows(&inp.x), Array1::from(inp.y), Array1::from(inp.w)).unwrap();
    let kernel: Box<dyn Kernel> =
        Box::new(SquaredExponentialArd::new(inp.kernel_variance, inp.lengthscales).unwrap());
    let gp = SparseGp::new(
        kernel,
        rows(&inp.z),
        inp.noise_variance,
        0.0,
        inp.mean,
        inp.jitter,
    )
    .unwrap();
    (gp, data)
}

fn timed<R>(reps: usize, mut f: impl FnMut() -> R) -> (Vec<f64>, R) {
    let mut last = f();
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        last = f();
        times.push(t0.elapsed().as_secs_f64());
    }
    (times, last)
}

fn times_json(t: &[f64]) -> String {
    serde_json::to_string(t).unwrap()
}

fn bound(path: &str, reps: usize) {
    let (gp, data) = load(path);
    let (n, m, d) = (data.len(), gp.num_inducing(), gp.input_dim());
    for threads in [1, 2] {
        let pool = pool(threads);
        let mut ws = Workspace::new();
        pool.install(|| gp.bound_and_grad_with(&data, &mut ws).unwrap());
        let (times, (value, _)) = timed(reps, || {
            pool.install(|| gp.bound_and_grad_with(&data, &mut ws).unwrap())
        });
        println!(
            r#"{{"kind":"bound","N":{n},"M":{m},"D":{d},"threads":{threads},"times":{},"bound":{value}}}"#,
            times_json(&times)
        );
    }
}

fn fit(path: &str, reps: usize, options: &FitOptions) {
    let (gp, data) = load(path);
    let (n, m, d) = (data.len(), gp.num_inducing(), gp.input_dim());
    let pool = pool(1);
    let (times, out) = timed(reps, || {
        pool.install(|| {
            let mut g = gp.clone();
            fit_sparse_gp(&mut g, &data, options).unwrap()
        })
    });
    println!(
        r#"{{"kind":"fit","N":{n},"M":{m},"D":{d},"threads":1,"times":{},"iterations":{},"evaluations":{},"bound":{},"stop":{}}}"#,
        times_json(&times),
        out.iterations,
        out.evaluations,
        out.bound,
        serde_json::to_string(&out.stop).unwrap()
    );
}

fn serve(path: &str, options: &FitOptions) {
    let (gp, data) = load(path);
    // One thread, like `--fit`; the objective lives inside the pool (it is not `Sync`).
    pool(1).install(|| {
        let objective = FitObjective::new(&gp, &data, options).unwrap();
        println!(r#"{{"start":{}}}"#, times_json(&objective.start()));
        for line in std::io::stdin().lock().lines() {
            let params: Vec<f64> = serde_json::from_str(&line.unwrap()).expect("a JSON array");
            let (cost, grad) = objective.evaluate(&params);
            // Points that cannot be evaluated go out as the largest finite cost.
            let cost = if cost.is_finite() { cost } else { f64::MAX };
            println!(r#"{{"cost":{cost},"grad":{}}}"#, times_json(&grad));
        }
        let (bound, evaluations) = objective.best();
        println!(r#"{{"bound":{bound},"evaluations":{evaluations}}}"#);
    });
}

fn envs(steps: usize, reps: usize) {
    gpstps_envs::link();
    for name in [
        "CartPole-v1",
        "Pendulum-v1",
        "MountainCarContinuous-v0",
        "MountainCar-v0",
        "Acrobot-v1",
    ] {
        let spec: Box<dyn EnvSpec> =
            serde_json::from_str(&format!(r#"{{"type": "{name}"}}"#)).unwrap();
        let mut env = spec.make().unwrap();
        let mut rng = Lcg::new(3);
        let acts: Vec<Action> = (0..steps)
            .map(|_| match env.action_space() {
                ActionSpace::Discrete { n } => {
                    Action::Discrete(((rng.next() * n as f64) as usize).min(n - 1))
                }
                ActionSpace::Continuous { low, high } => Action::Continuous(
                    low.iter()
                        .zip(&high)
                        .map(|(&l, &h)| rng.uniform(l, h))
                        .collect(),
                ),
            })
            .collect();
        let mut episode = 0;
        let (times, _) = timed(reps, || {
            env.reset(episode);
            let mut t = 0;
            for a in &acts {
                let ctx = TickContext {
                    tick: t,
                    starts_segment: true,
                    remaining: 1,
                    segment_duration: 1,
                };
                let s = env.step(a, &ctx).unwrap();
                t += 1;
                if s.terminated || s.truncated || t >= 200 {
                    episode += 1;
                    env.reset(episode);
                    t = 0;
                }
            }
        });
        println!(
            r#"{{"kind":"env","env":"{name}","steps":{steps},"times":{}}}"#,
            times_json(&times)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut reps = 7;
    let mut mode = "";
    let mut options = FitOptions::default();
    let mut i = 0;
    while i < args.len() {
        let a = args[i].as_str();
        match a {
            "--reps" => {
                i += 1;
                reps = args[i].parse().expect("--reps K");
            }
            "--bound" | "--fit" | "--serve" => mode = a,
            "--options" => {
                i += 1;
                options = serde_json::from_str(&args[i]).expect("--options JSON (FitOptions)");
            }
            "--envs" => {
                i += 1;
                envs(args[i].parse().expect("--envs STEPS"), reps);
                mode = "";
            }
            _ if a.starts_with("--") => {} // cargo's own flags, e.g. --bench
            path => match mode {
                "--bound" => bound(path, reps),
                "--fit" => fit(path, reps, &options),
                "--serve" => serve(path, &options),
                _ => {}
            },
        }
        i += 1;
    }
}
