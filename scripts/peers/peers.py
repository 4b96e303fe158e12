#!/usr/bin/env python3
"""Side-by-side timings of gpstps against GPflow 2.11 (SGPR) and Gymnasium 1.4, in one run.

Run through `scripts/peers/run.sh` (which makes the virtual environment first). The script:

1. writes the data sets (the `stps gp` JSON format) to `target/peers/data/`;
2. in alternating rounds, times gpstps in-process (`cargo bench --bench peers`) and GPflow
   on the same files: the weighted bound plus its full gradient (pseudo-inputs included),
   1 and 2 threads for gpstps, 2 threads for TensorFlow; and a fresh L-BFGS fit from the same
   start (GPflow: `gpflow.optimizers.Scipy().minimize`, at most 100 iterations like gpstps;
   each side on its own default stopping rule, or with `--iterations K` both on the same
   one: exactly K iterations, every tolerance off, so that the times compare equal work);
3. times Gymnasium's unwrapped environments on the step loop of `benches/envs.rs`;
4. checks that the bounds agree, and writes the tables (medians over rounds, with the
   spread) to `target/peers/report.md` and, with `--write`, into BENCHMARKS.md between the
   `<!-- peers:begin -->` and `<!-- peers:end -->` markers (with `--iterations K`, between
   `<!-- peers-K-iterations:begin -->` and `<!-- peers-K-iterations:end -->`).

Weights enter GPflow as heteroscedastic noise, variance sigma^2 / w_i (a likelihood
variance function of an extra input column that the kernel does not see); gpstps's bound
equals GPflow's ELBO plus 1/2 sum log w_i.
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "target" / "peers"
DATA = OUT / "data"

# (N, M, D): the bound-plus-gradient speed goals (BENCHMARKS.md, 2.1), and policy-search fit sizes.
BOUND_SIZES = [(1_000, 20, 2), (10_000, 50, 2), (100_000, 200, 2)]
FIT_SIZES = [(100, 5, 1), (300, 10, 2), (1_000, 20, 3), (1_000, 5, 1), (100, 20, 3)]
ENVS = ["CartPole-v1", "Pendulum-v1", "MountainCarContinuous-v0", "MountainCar-v0", "Acrobot-v1"]
ENV_STEPS = 50_000
EPISODE = 200


def make_data(n, m, d, seed):
    """Inputs in [-2, 2]^D, y = sin(sum x) + noise, weights in [0.1, 3], Z on random points."""
    import numpy as np

    rng = np.random.default_rng(seed)
    x = rng.uniform(-2.0, 2.0, size=(n, d))
    y = np.sin(x.sum(axis=1)) + 0.1 * rng.uniform(-1.0, 1.0, size=n)
    w = rng.uniform(0.1, 3.0, size=n)
    z = rng.uniform(-2.0, 2.0, size=(m, d))
    return {
        "X": x.tolist(),
        "y": y.tolist(),
        "w": w.tolist(),
        "Z": z.tolist(),
        "kernel_variance": 1.0,
        "lengthscales": [0.8] * d,
        "noise_variance": 0.1,
        "mean": 0.0,
        "jitter": 1e-6,
    }


def data_file(kind, n, m, d):
    return DATA / f"{kind}-N{n}-M{m}-D{d}.json"


def write_data():
    DATA.mkdir(parents=True, exist_ok=True)
    seed = 0
    for kind, sizes in (("bound", BOUND_SIZES), ("fit", FIT_SIZES)):
        for n, m, d in sizes:
            seed += 1
            path = data_file(kind, n, m, d)
            if not path.exists():
                path.write_text(json.dumps(make_data(n, m, d, seed)))


# ----- gpstps -----


def run_ours(args):
    """One round of gpstps timings (a separate process: `cargo bench --bench peers`)."""
    cmd = ["cargo", "bench", "--quiet", "--bench", "peers", "--", "--reps", str(args.reps)]
    if args.iterations:
        rule = {"max_iters": args.iterations, "tolerance_grad": 0.0, "tolerance_cost": 0.0}
        cmd += ["--options", json.dumps(rule)]
    cmd += ["--bound"] + [str(data_file("bound", *s)) for s in BOUND_SIZES]
    cmd += ["--fit"] + [str(data_file("fit", *s)) for s in FIT_SIZES]
    cmd += ["--envs", str(ENV_STEPS)]
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


# ----- GPflow -----


def gpflow_setup(threads):
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    import tensorflow as tf

    tf.config.threading.set_intra_op_parallelism_threads(threads)
    tf.config.threading.set_inter_op_parallelism_threads(threads)
    import gpflow

    gpflow.config.set_default_float("float64")
    return tf, gpflow


def gpflow_model(tf, gpflow, data):
    import numpy as np

    x = np.asarray(data["X"], dtype=np.float64)
    d = x.shape[1]
    w = np.asarray(data["w"], dtype=np.float64)[:, None]
    xw = np.hstack([x, w])  # the last column carries the weight, unseen by the kernel
    y = np.asarray(data["y"], dtype=np.float64)[:, None]
    z = np.hstack([np.asarray(data["Z"], dtype=np.float64), np.ones((len(data["Z"]), 1))])

    class WeightedVariance(gpflow.functions.Function):
        """sigma^2 / w_i, with w_i the last input column."""

        def __init__(self, s2):
            super().__init__()
            self.s2 = gpflow.Parameter(s2, transform=gpflow.utilities.positive())

        def __call__(self, X):
            return self.s2 / X[:, -1:]

    kernel = gpflow.kernels.SquaredExponential(
        variance=data["kernel_variance"], lengthscales=data["lengthscales"], active_dims=list(range(d))
    )
    gpflow.config.set_default_jitter(data["jitter"])
    model = gpflow.models.SGPR(
        (xw, y),
        kernel=kernel,
        inducing_variable=z,
        likelihood=gpflow.likelihoods.Gaussian(variance=WeightedVariance(data["noise_variance"])),
        mean_function=gpflow.mean_functions.Constant(data["mean"]),
    )
    # The dummy column of Z is not a parameter of the bound.
    half_sum_log_w = 0.5 * float(np.log(w).sum())
    return model, half_sum_log_w


def time_calls(f, reps):
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return times


def run_gpflow(args):
    """One round of GPflow timings, 2 threads."""
    tf, gpflow = gpflow_setup(2)
    results = []
    for n, m, d in BOUND_SIZES:
        data = json.loads(data_file("bound", n, m, d).read_text())
        model, half_log_w = gpflow_model(tf, gpflow, data)
        variables = model.trainable_variables

        @tf.function
        def value_and_grad():
            with tf.GradientTape() as tape:
                loss = model.training_loss()
            return loss, tape.gradient(loss, variables)

        for _ in range(2):  # trace, warm up
            loss, _ = value_and_grad()
        times = time_calls(lambda: [t.numpy() for t in tf.nest.flatten(value_and_grad())], args.reps)
        results.append(
            {"kind": "bound", "N": n, "M": m, "D": d, "times": times, "bound": -float(loss) + half_log_w}
        )
    for n, m, d in FIT_SIZES:
        data = json.loads(data_file("fit", n, m, d).read_text())
        model, half_log_w = gpflow_model(tf, gpflow, data)
        start = [v.numpy() for v in model.trainable_variables]
        opt = gpflow.optimizers.Scipy()

        def fit():
            for v, s in zip(model.trainable_variables, start):
                v.assign(s)
            options = {"maxiter": args.iterations or 100}
            if args.iterations:
                options.update(ftol=0.0, gtol=0.0)
            return opt.minimize(model.training_loss, model.trainable_variables, options=options)

        t0 = time.perf_counter()
        res = fit()  # traces the compiled loss (cached for the calls below)
        first = time.perf_counter() - t0
        times = []
        for _ in range(max(2, args.reps // 2)):
            t0 = time.perf_counter()
            res = fit()
            times.append(time.perf_counter() - t0)
        results.append(
            {
                "kind": "fit",
                "N": n,
                "M": m,
                "D": d,
                "times": times,
                "first_call": first,
                "iterations": int(res.nit),
                "evaluations": int(res.nfev),
                "bound": -float(model.training_loss()) + half_log_w,
            }
        )
    return results


# ----- Gymnasium -----


def run_gymnasium(args):
    import gymnasium as gym
    import numpy as np

    results = []
    for name in ENVS:
        env = gym.make(name).unwrapped
        rng = np.random.default_rng(3)
        if isinstance(env.action_space, gym.spaces.Discrete):
            acts = [int(a) for a in rng.integers(0, env.action_space.n, size=ENV_STEPS)]
        else:
            lo, hi = env.action_space.low, env.action_space.high
            acts = [rng.uniform(lo, hi).astype(env.action_space.dtype) for _ in range(ENV_STEPS)]

        def loop():
            env.reset(seed=0)
            t = 0
            for a in acts:
                _, _, term, trunc, _ = env.step(a)
                t += 1
                if term or trunc or t >= EPISODE:
                    env.reset()
                    t = 0

        loop()
        times = time_calls(loop, max(3, args.reps // 2))
        results.append({"kind": "env", "env": name, "steps": ENV_STEPS, "times": times})
    return results


# ----- report -----


def med(xs):
    return statistics.median(xs)


def spread(xs):
    return f"{min(xs):.3g}-{max(xs):.3g}"


def fmt_time(s):
    if s < 1e-3:
        return f"{s * 1e6:.0f} µs"
    if s < 1.0:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def report(rounds_ours, rounds_gpflow, rounds_gym, iterations=None):
    """Markdown tables: per round the median over repetitions, then the median (and range)
    over rounds of the per-round ratios."""
    lines = []
    key = lambda r: (r["kind"], r.get("N"), r.get("M"), r.get("D"), r.get("threads"), r.get("env"))

    def per_round(rounds):
        return [{key(r): r for r in rnd} for rnd in rounds]

    ours = per_round(rounds_ours)
    theirs = per_round(rounds_gpflow)
    gym = per_round(rounds_gym)

    lines.append("| N | M | D | gpstps 1 thread | gpstps 2 threads | GPflow 2 threads | ratio (2 vs 2), median (range over rounds) | bound gpstps | bound GPflow | rel. diff |")
    lines.append("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst_rel = 0.0
    for n, m, d in BOUND_SIZES:
        o1 = [med(r[("bound", n, m, d, 1, None)]["times"]) for r in ours]
        o2 = [med(r[("bound", n, m, d, 2, None)]["times"]) for r in ours]
        g = [med(r[("bound", n, m, d, None, None)]["times"]) for r in theirs]
        ratios = [gg / oo for gg, oo in zip(g, o2)]
        bo = ours[0][("bound", n, m, d, 2, None)]["bound"]
        bg = theirs[0][("bound", n, m, d, None, None)]["bound"]
        rel = abs(bo - bg) / abs(bg)
        worst_rel = max(worst_rel, rel)
        lines.append(
            f"| {n:,} | {m} | {d} | {fmt_time(med(o1))} | {fmt_time(med(o2))} | {fmt_time(med(g))} | "
            f"**{med(ratios):.1f}x** ({spread(ratios)}) | {bo:.10g} | {bg:.10g} | {rel:.1e} |"
        )
    lines.append("")
    rule = (
        f"exactly {iterations} iterations on both sides, every tolerance off"
        if iterations
        else "at most 100 iterations on both sides, each on its own default stopping rule"
    )
    lines.append(f"Fresh L-BFGS fits from the same start ({rule}; gpstps one thread, GPflow two; GPflow's compiled loss reused between calls, its first call with tracing beside it):")
    lines.append("")
    lines.append("| N | M | D | gpstps fit | iterations / evaluations | GPflow `Scipy().minimize` | iterations / evaluations | first call (tracing) | ratio, median (range) | bound gpstps | bound GPflow |")
    lines.append("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, m, d in FIT_SIZES:
        o = [med(r[("fit", n, m, d, 1, None)]["times"]) for r in ours]
        g = [med(r[("fit", n, m, d, None, None)]["times"]) for r in theirs]
        ratios = [gg / oo for gg, oo in zip(g, o)]
        ro = ours[0][("fit", n, m, d, 1, None)]
        rg = theirs[0][("fit", n, m, d, None, None)]
        first = med([r[("fit", n, m, d, None, None)]["first_call"] for r in theirs])
        lines.append(
            f"| {n:,} | {m} | {d} | {fmt_time(med(o))} | {ro['iterations']} / {ro['evaluations']} | "
            f"{fmt_time(med(g))} | {rg['iterations']} / {rg['evaluations']} | {fmt_time(first)} | "
            f"**{med(ratios):.0f}x** ({spread(ratios)}) | {ro['bound']:.8g} | {rg['bound']:.8g} |"
        )
    lines.append("")
    lines.append(f"Environment steps per second, one thread ({ENV_STEPS:,} random steps, a reset at termination or after {EPISODE} steps; Gymnasium `env.unwrapped`):")
    lines.append("")
    lines.append("| environment | gpstps | Gymnasium 1.4 | ratio, median (range) |")
    lines.append("|---|---:|---:|---:|")
    for name in ENVS:
        o = [ENV_STEPS / med(r[("env", None, None, None, None, name)]["times"]) for r in ours]
        g = [ENV_STEPS / med(r[("env", None, None, None, None, name)]["times"]) for r in gym]
        ratios = [oo / gg for oo, gg in zip(o, g)]
        lines.append(f"| {name} | {med(o) / 1e6:.1f} M | {med(g) / 1e3:.0f} k | **{med(ratios):.0f}x** ({spread(ratios)}) |")
    return "\n".join(lines), worst_rel


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="alternating rounds of both sides")
    ap.add_argument("--reps", type=int, default=7, help="timed repetitions per round")
    ap.add_argument("--write", action="store_true", help="write the tables into BENCHMARKS.md")
    ap.add_argument(
        "--iterations", type=int, default=None,
        help="fits of exactly K iterations on both sides, tolerances off (default: each side's own rule)",
    )
    args = ap.parse_args()

    write_data()
    subprocess.run(["cargo", "bench", "--quiet", "--bench", "peers", "--no-run"], cwd=ROOT, check=True)
    rounds_ours, rounds_gpflow, rounds_gym = [], [], []
    for k in range(args.rounds):
        print(f"round {k + 1}/{args.rounds}: gpstps", file=sys.stderr)
        rounds_ours.append(run_ours(args))
        print(f"round {k + 1}/{args.rounds}: GPflow", file=sys.stderr)
        # A fresh interpreter per round, like the gpstps side.
        out = subprocess.run(
            [sys.executable, __file__, "--_gpflow", str(args.reps), str(args.iterations or 0)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        rounds_gpflow.append(json.loads(out.strip().splitlines()[-1]))
        print(f"round {k + 1}/{args.rounds}: Gymnasium", file=sys.stderr)
        rounds_gym.append(run_gymnasium(args))

    table, worst = report(rounds_ours, rounds_gpflow, rounds_gym, args.iterations)
    import gpflow
    import gymnasium
    import tensorflow as tf

    flag = f" --iterations {args.iterations}" if args.iterations else ""
    header = (
        f"Measured by `scripts/peers/run.sh --rounds {args.rounds} --reps {args.reps}{flag}` ({args.rounds} alternating rounds, {args.reps} "
        f"repetitions each; {platform.processor() or platform.machine()}, {os.cpu_count()} cores; "
        f"GPflow {gpflow.__version__} on TensorFlow {tf.__version__}, Gymnasium {gymnasium.__version__}). "
        f"Largest relative difference of the bounds: {worst:.1e}."
    )
    text = header + "\n\n" + table + "\n"
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "report.md").write_text(text)
    (OUT / "raw.json").write_text(json.dumps({"gpstps": rounds_ours, "gpflow": rounds_gpflow, "gymnasium": rounds_gym}))
    print(text)
    if worst > 1e-8:
        print(f"the bounds disagree: {worst:.2e}", file=sys.stderr)
        sys.exit(1)
    if args.write:
        bench = ROOT / "BENCHMARKS.md"
        s = bench.read_text()
        # Each stopping rule has its own place.
        tag = f"peers-{args.iterations}-iterations" if args.iterations else "peers"
        begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
        if begin in s and end in s:
            s = s[: s.index(begin) + len(begin)] + "\n" + text + s[s.index(end) :]
        else:
            s = s.rstrip("\n") + "\n\n" + begin + "\n" + text + end + "\n"
        bench.write_text(s)


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--_gpflow":
        ns = argparse.Namespace(reps=int(sys.argv[2]), iterations=int(sys.argv[3]) or None)
        print(json.dumps(run_gpflow(ns)))
    else:
        main()
