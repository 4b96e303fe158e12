"""GPSTPS learning Gymnasium's own Python Pendulum-v1 through `gpstps.run`, against the same
config on the Rust task, back to back in one process: greedy return per seed, seeds at the
goal (>= -400), and the wall time and CPU time (`time.process_time`: every thread of the
process, Rust's and Python's) of each.

The shipped config (experiments/pendulum.toml) was tuned on base seed 0; the default base
seed here is 1000, on which nothing was chosen.

Run: python python/benches/python_pendulum.py [OUT_DIR] [--seeds N] [--base-seed S] [--threads T]"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import List

import gpstps

ROOT = Path(__file__).resolve().parents[2]
GOAL = -400.0


def greedy_returns(out: Path, method: str) -> List[float]:
    ev = gpstps.results(out)["eval"]
    rows = ev[(ev["method"] == method) & (ev["mode"] == "greedy")]
    return [float(r) for r in rows[rows["seed"].argsort()]["mean_return"]]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out", nargs="?", default="results/python-pendulum")
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--base-seed", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    config = ROOT / "experiments" / "pendulum.toml"
    out = Path(args.out)
    print(f"{'task':30} {'wall s':>8} {'CPU s':>8} {'mean greedy':>12} {'seeds >= -400':>14}  per seed")
    for label, env in [("Rust Pendulum-v1", None), ("Gymnasium Pendulum-v1 (Python)", "Pendulum-v1")]:
        folder = out / ("rust" if env is None else "python")
        start, cpu = time.perf_counter(), time.process_time()
        gpstps.run(
            config,
            env=env,
            out=folder,
            seeds=args.seeds,
            base_seed=args.base_seed,
            threads=args.threads,
            method="gpstps",
            restart=True,
        )
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu
        returns = greedy_returns(folder, "gpstps")
        at_goal = sum(r >= GOAL for r in returns)
        mean = sum(returns) / len(returns)
        seeds = " ".join(f"{r:.0f}" for r in returns)
        print(f"{label:30} {wall:>8.1f} {cpu:>8.1f} {mean:>12.1f} {at_goal:>9} / {len(returns):<3}  {seeds}")


if __name__ == "__main__":
    main()
