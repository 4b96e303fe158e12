"""GPSTPS against Stable-Baselines3's PPO learning durations the way TempoRL does: PPO picks a
(strategy, duration) pair through `gpstps.SelfTriggered(..., flat=True)` (action `k` is
strategy `k // tau_max` held `k % tau_max + 1` ticks, one step a segment run by the Rust
engine's gate), on the paper's crane settings 1 and 2, with the same tau_max and the same
budget of training episodes as the shipped configs (1,000), and PPO also with ten times as
many. Greedy return and decisions per episode over 200 evaluation episodes per seed.

PPO keeps SB3's defaults but for a shorter rollout (n_steps = 256, batch 64: the default 2,048
segments would be about 150 episodes between updates, 7 updates in 1,000 episodes). GPSTPS runs
the shipped config (`experiments/crane-setting{1,2}.toml`, tuned on base seed 0) on base seed
1000 through `gpstps.run`. PPO's seeds are 0..N-1 (torch and the env), its evaluation episodes
seeds 10**6 + k.

Needs stable-baselines3 (and so torch, a large wheel: not in CI):
    pip install ./python stable-baselines3
Run: python python/examples/sb3_ppo_durations.py [--seeds 5] [--out results/sb3-ppo]"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

import gpstps

ROOT = Path(__file__).resolve().parents[2]
TAU_MAX = 6
EPISODES = 1000
EVAL_EPISODES = 200


def ppo_scores(setting: int, seed: int, episodes: int) -> Tuple[float, float, float]:
    """Greedy mean return and decisions per episode of PPO trained for `episodes`, and the
    training's wall seconds."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import StopTrainingOnMaxEpisodes

    env = gpstps.SelfTriggered(gpstps.make("crane", setting=setting), tau_max=TAU_MAX, flat=True)
    env.reset(seed=seed)
    model = PPO("MlpPolicy", env, n_steps=256, batch_size=64, seed=seed, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=10**9, callback=StopTrainingOnMaxEpisodes(episodes))
    seconds = time.perf_counter() - start
    returns: List[float] = []
    decisions: List[int] = []
    for k in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=10**6 + k)
        total, done, info = 0.0, False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(int(action))
            total += reward
            done = terminated or truncated
        returns.append(total)
        decisions.append(info["decisions"])
    return float(np.mean(returns)), float(np.mean(decisions)), seconds


def gpstps_scores(setting: int, seeds: int, out: Path) -> Tuple[List[float], List[float], float]:
    """Greedy mean return and decisions of each GPSTPS seed, and the run's wall seconds."""
    start = time.perf_counter()
    folder = gpstps.run(
        ROOT / "experiments" / f"crane-setting{setting}.toml",
        out=out / f"gpstps-setting{setting}",
        seeds=seeds,
        base_seed=1000,
        method="gpstps",
        threads=1,
    )
    seconds = time.perf_counter() - start
    ev = gpstps.results(folder)["eval"]
    rows = ev[(ev["method"] == "gpstps") & (ev["mode"] == "greedy")]
    rows = rows[rows["seed"].argsort()]
    return rows["mean_return"].tolist(), rows["mean_decisions"].tolist(), seconds


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", default="results/sb3-ppo")
    args = parser.parse_args()
    out = Path(args.out)
    print(
        f"{'task':16} {'method':26} {'greedy return':>22} {'decisions':>10} {'train s':>8}"
    )
    for setting in (1, 2):
        returns, decisions, seconds = gpstps_scores(setting, args.seeds, out)
        rows: Dict[str, Tuple[List[float], List[float], float]] = {
            f"GPSTPS ({EPISODES} episodes)": (returns, decisions, seconds),
        }
        for budget in (EPISODES, 10 * EPISODES):
            scores = [ppo_scores(setting, seed, budget) for seed in range(args.seeds)]
            rows[f"PPO ({budget} episodes)"] = (
                [s[0] for s in scores],
                [s[1] for s in scores],
                sum(s[2] for s in scores),
            )
        for method, (r, d, s) in rows.items():
            spread = f"{np.mean(r):.3f} +- {np.std(r, ddof=1):.3f}"
            print(
                f"crane setting {setting:<2} {method:26} {spread:>22} {np.mean(d):>10.1f} {s:>8.0f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
