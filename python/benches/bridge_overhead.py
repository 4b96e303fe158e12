"""What the bridge adds when the Rust engine steps a Python environment: Gymnasium's own Python
CartPole-v1 and Pendulum-v1 (as `gymnasium.make` gives them), stepped through `gpstps.run`
by a method that learns nothing (uniformly random strategies, or a constant torque, held one
tick each), against a plain Python loop that resets and steps the same environment with the
same kind of actions. Both sides are timed per environment step, in this process's CPU time
(`time.process_time`, all threads), best of three interleaved rounds.

Run: python python/benches/bridge_overhead.py [EPISODES]"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Dict, Tuple

import gymnasium as gym
import numpy as np

import gpstps


def method_for(env_id: str) -> Dict[str, Any]:
    if env_id == "CartPole-v1":
        action: Dict[str, Any] = {"type": "uniform_action"}
    else:
        # A GP that is never fitted: its prior mean, a constant torque.
        action = {"type": "gp_continuous", "sample_latent": False}
    return {
        "name": "still",
        "action": action,
        "duration": {"type": "fixed", "duration": 1},
        "learner": {"type": "none"},
    }


def plain_loop(env_id: str, episodes: int) -> Tuple[float, int]:
    """CPU seconds and steps of `episodes` episodes of a plain Python loop."""
    env = gym.make(env_id)
    rng = np.random.default_rng(0)
    discrete = isinstance(env.action_space, gym.spaces.Discrete)
    constant = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    steps = 0
    start = time.process_time()
    for episode in range(episodes):
        env.reset(seed=episode)
        while True:
            action = int(rng.integers(2)) if discrete else constant
            _, _, terminated, truncated, _ = env.step(action)
            steps += 1
            if terminated or truncated:
                break
    return time.process_time() - start, steps


def through_gpstps(env_id: str, episodes: int, scratch: Path) -> Tuple[float, int]:
    """CPU seconds and steps of `gpstps.run` sampling `episodes` episodes (and evaluating one)."""
    config = {
        "seeds": 1,
        "iterations": 1,
        "episodes_per_iteration": episodes,
        "eval_episodes": 1,
        "tau_max": 1,
        "env": {"type": "gymnasium", "id": env_id},
        "methods": [method_for(env_id)],
    }
    start = time.process_time()
    out = gpstps.run(config, out=scratch / env_id, threads=1, restart=True)
    seconds = time.process_time() - start
    res = gpstps.results(out)
    ticks = sum(float((t["mean_ticks"] * t["episodes"]).sum()) for t in (res["curves"], res["eval"]))
    return seconds, int(round(ticks))


def main() -> None:
    episodes = int(sys.argv[1]) if len(sys.argv) > 1 else 500
    print(f"{'task':14} {'plain loop us/step':>19} {'gpstps.run us/step':>19} {'added':>7}")
    with tempfile.TemporaryDirectory() as scratch:
        for env_id in ["CartPole-v1", "Pendulum-v1"]:
            plain, bridged = [], []
            for _ in range(3):
                seconds, steps = plain_loop(env_id, episodes)
                plain.append(seconds / steps)
                seconds, steps = through_gpstps(env_id, episodes, Path(scratch))
                bridged.append(seconds / steps)
            ours, theirs = min(bridged), min(plain)
            print(f"{env_id:14} {theirs * 1e6:>19.2f} {ours * 1e6:>19.2f} {ours / theirs - 1:>7.1%}")


if __name__ == "__main__":
    main()
