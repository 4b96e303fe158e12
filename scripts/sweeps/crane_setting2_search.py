#!/usr/bin/env python3
"""Random search over the learning settings of crane setting 2, for its learning goal
(greedy return >= 1.44, 90% of the reference 1.6, in 9 of 10 seeds within 1,000 episodes).

Each candidate is experiments/crane-setting2.toml with some settings changed (learner,
REPS epsilon, pseudo-inputs, the duration policy's noise floor and lengthscale bound, the
action GP's noise, replay, and the split of the 1,000 episodes into iterations); it runs
with `stps run` on 10 seeds. The best candidates are then run again on fresh seeds (other
base seeds), since the best of many candidates on the same 10 seeds is partly chance.

    cargo build --release
    python3 scripts/sweeps/crane_setting2_search.py [--candidates 90] [--top 3] [--out DIR]

The fixed grids around the shipped config (more, smaller iterations with more replay; 100 or
200 episodes in each fit; REPS bounds above this search's range) are sweep files:
`stps sweep experiments/sweeps/crane-setting2-{schedules,replay,epsilon}.toml`.

Prints one line per run: the greedy mean, the seeds at 1.44 and at 1.28 (80%), and each
seed's greedy return. Uses the Python standard library only.
"""

import argparse
import csv
import os
import random
import subprocess

TEMPLATE = """\
seeds = 10
base_seed = {base_seed}
iterations = {iterations}
episodes_per_iteration = {episodes}
eval_episodes = 200
tau_max = 6

[env]
type = "crane"
setting = 2

[[methods]]
name = "gpstps"

[methods.action]
type = "gp_binary"
prior_mean = 0.5
min_probability = 0.0

[methods.action.gp]
inducing_points = {action_m}
noise_variance = {action_noise}
noise_floor = 0.0
kernel = {{ type = "se_ard", variance = 0.25, lengthscales = [1.0] }}
optimiser = {{ max_iters = 100, lengthscale_bounds = [{action_min_lengthscale}, 2.0], variance_bounds = [0.1, 1.0] }}

[methods.duration]
type = "gp_duration"
input = "state_action"
prior_mean = 3.5

[methods.duration.gp]
inducing_points = {duration_m}
noise_variance = 2.0
noise_floor = {duration_floor}
kernel = {{ type = "se_ard", variance = 1.0, lengthscales = [1.0] }}
optimiser = {{ max_iters = 100, lengthscale_bounds = [{duration_min_lengthscale}, 2.0], variance_bounds = [1.0, 10.0] }}

[methods.learner]
{learner}
transform = {{ type = "reps", epsilon = {epsilon} }}
replay_batches = {replay}
"""

SHIPPED = dict(
    learner='type = "variational"',
    epsilon=0.8,
    action_m=5,
    duration_m=5,
    duration_floor=0.3,
    duration_min_lengthscale=0.3,
    action_min_lengthscale=0.3,
    action_noise=0.25,
    replay=1,
    schedule=(40, 25),
)

SPACE = dict(
    learner=['type = "variational"', 'type = "advantage"\ngamma = 1.0'],
    epsilon=[0.5, 0.65, 0.8, 1.0],
    action_m=[5, 10],
    duration_m=[5, 10, 15],
    duration_floor=[0.1, 0.2, 0.3, 0.5],
    duration_min_lengthscale=[0.3, 0.5],
    action_min_lengthscale=[0.3, 0.5],
    action_noise=[0.1, 0.25],
    replay=[0, 1, 2],
    # (iterations, episodes per iteration): always 1,000 episodes.
    schedule=[(40, 25), (50, 20), (25, 40)],
)

BAR, BAR80 = 1.44, 1.28

def describe(p):
    learner = "advantage" if "advantage" in p["learner"] else "variational"
    keys = [k for k in SPACE if k not in ("learner", "schedule")]
    it, ep = p["schedule"]
    return f"{learner} " + " ".join(f"{k}={p[k]}" for k in keys) + f" schedule={it}x{ep}"


def run(stps, out, name, params, base_seed, threads=None):
    it, ep = params["schedule"]
    fields = {k: v for k, v in params.items() if k != "schedule"}
    text = TEMPLATE.format(base_seed=base_seed, iterations=it, episodes=ep, **fields)
    os.makedirs(out, exist_ok=True)
    config = os.path.join(out, f"{name}.toml")
    with open(config, "w") as f:
        f.write(text)
    folder = os.path.join(out, name)
    subprocess.run(
        [stps, "run", config, "--out", folder, "--quiet", "--restart"]
        + (["--threads", threads] if threads else []),
        check=True,
        capture_output=True,
    )
    with open(os.path.join(folder, "eval.csv")) as f:
        greedy = [float(r["mean_return"]) for r in csv.DictReader(f) if r["mode"] == "greedy"]
    mean = sum(greedy) / len(greedy)
    at_bar = sum(g >= BAR for g in greedy)
    at_80 = sum(g >= BAR80 for g in greedy)
    per_seed = " ".join(f"{g:.2f}" for g in greedy)
    print(
        f"{name:>12}  base seed {base_seed}  mean {mean:.3f}  at {BAR}: {at_bar:2d}/10  "
        f"at {BAR80}: {at_80:2d}/10  [{per_seed}]  {describe(params)}",
        flush=True,
    )
    return at_bar, mean


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--candidates", type=int, default=90)
    ap.add_argument("--top", type=int, default=3, help="candidates run again on fresh seeds")
    ap.add_argument("--fresh-base-seeds", default="1,2")
    ap.add_argument("--seed", type=int, default=42, help="of the random search itself")
    ap.add_argument("--stps", default="target/release/stps")
    ap.add_argument("--out", default="results/crane-setting2-search")
    ap.add_argument("--threads", help="passed to stps run (default: all cores)")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    scored = []
    run(args.stps, args.out, "shipped", SHIPPED, 0, args.threads)
    for i in range(args.candidates):
        params = {k: rng.choice(v) for k, v in SPACE.items()}
        at_bar, mean = run(args.stps, args.out, f"c{i:03d}", params, 0, args.threads)
        scored.append((at_bar, mean, i, params))
    scored.sort(key=lambda s: (s[0], s[1]), reverse=True)
    print(f"\nthe best {args.top} on fresh seeds, and the shipped config:")
    fresh = [int(b) for b in args.fresh_base_seeds.split(",") if b]
    for _, _, i, params in scored[: args.top]:
        for b in fresh:
            run(args.stps, args.out, f"c{i:03d}-b{b}", params, b, args.threads)
    for b in fresh:
        run(args.stps, args.out, f"shipped-b{b}", SHIPPED, b, args.threads)


if __name__ == "__main__":
    main()
