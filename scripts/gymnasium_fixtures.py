#!/usr/bin/env python3
"""Record Gymnasium classic-control trajectories as JSON fixtures for `envs/tests/classic.rs`.

How to run (from the repository root; needs only `gymnasium` and the numpy it pulls in):

    python3 -m venv /tmp/gymvenv
    /tmp/gymvenv/bin/pip install gymnasium
    /tmp/gymvenv/bin/python scripts/gymnasium_fixtures.py            # writes envs/tests/fixtures/classic/
    /tmp/gymvenv/bin/python scripts/gymnasium_fixtures.py --out DIR  # somewhere else

The fixtures were recorded with gymnasium 1.4.0 and numpy 2.4.6 (numpy >= 2 matters: its
NEP 50 promotion rules decide where MountainCarContinuous computes in float32). The output
is deterministic: running the script again with the same versions rewrites identical files.

For each environment (`CartPole-v1`, `Pendulum-v1`, `MountainCar-v0`,
`MountainCarContinuous-v0`, `Acrobot-v1`) the script makes the environment with
`gymnasium.make(id)` (so Gymnasium's `TimeLimit` applies), and for each run resets it with a
seed, reads `env.unwrapped.state` as the initial state, and steps it with the run's actions
until it terminates or is truncated (or a run's step budget is spent). Actions come from a
seeded numpy generator: random actions, and a few simple controllers that reach the
terminal states or the time limit; continuous actions are passed as float64 arrays and often
lie outside the action bounds, to check the clipping. Each file holds:

    env_id, max_episode_steps, gymnasium_version, numpy_version, python_version, note,
    runs: [{name, seed, initial_state, initial_observation, actions,
            states, observations, rewards, terminated, truncated, [after_end]}]

`states[k]`, `observations[k]`, ... are what step `k` (0-based) returned, `states[k]` being
`env.unwrapped.state` after it (float64, or float32 widened to float64 where Gymnasium keeps
float32, as MountainCarContinuous does). Floats are written with Python's `repr` (shortest
round trip), nothing is rounded. CartPole's first run also records, as `after_end`, three
steps taken after termination (Gymnasium warns and returns reward 0.0; the Rust port
refuses them).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_OUT = ROOT / "envs" / "tests" / "fixtures" / "classic"


def floats(values) -> list[float]:
    """A state or observation as a list of Python floats (exact, float32 widened)."""
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def record_run(env, name: str, seed: int, policy, budget: int, after_end: int = 0) -> dict:
    """Reset `env` with `seed` and step it with `policy(state, t, rng)` until it ends.

    `budget` caps the number of steps; `after_end` more steps are taken after the episode
    terminated (Gymnasium allows it, with a warning) and recorded separately.
    """
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(1000 + seed)
    run = {
        "name": name,
        "seed": seed,
        "initial_state": floats(env.unwrapped.state),
        "initial_observation": floats(obs),
        "actions": [],
        "states": [],
        "observations": [],
        "rewards": [],
        "terminated": [],
        "truncated": [],
    }

    def step(action):
        passed = np.array(action, dtype=np.float64) if isinstance(action, list) else action
        obs, reward, terminated, truncated, _ = env.step(passed)
        return {
            "action": action,
            "state": floats(env.unwrapped.state),
            "observation": floats(obs),
            "reward": float(reward),
            "terminated": bool(terminated),
            "truncated": bool(truncated),
        }

    for t in range(budget):
        s = step(policy(np.asarray(env.unwrapped.state, dtype=np.float64), t, rng))
        run["actions"].append(s["action"])
        run["states"].append(s["state"])
        run["observations"].append(s["observation"])
        run["rewards"].append(s["reward"])
        run["terminated"].append(s["terminated"])
        run["truncated"].append(s["truncated"])
        if s["terminated"] or s["truncated"]:
            break
    if after_end:
        assert run["terminated"][-1], f"{name}: after_end needs a terminated run"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run["after_end"] = [
                step(policy(np.asarray(env.unwrapped.state), t, rng)) for t in range(after_end)
            ]
    return run


# --- policies: (state, t, rng) -> action --------------------------------------------------


def random_discrete(n: int):
    return lambda s, t, rng: int(rng.integers(n))


def random_box(low: float, high: float):
    """Uniform actions in [low, high) as a one-element list of floats (wider than the bounds)."""
    return lambda s, t, rng: [float(rng.uniform(low, high))]


def cartpole_balance(noise: float, until: int | None = None):
    """A bang-bang linear controller that keeps the pole up, with `noise` random actions;
    random actions only from step `until` on (so the pole falls late)."""

    def policy(s, t, rng):
        if until is not None and t >= until:
            return int(rng.integers(2))
        if rng.random() < noise:
            return int(rng.integers(2))
        x, x_dot, theta, theta_dot = s
        return int(0.05 * x + 0.3 * x_dot + 10.0 * theta + 2.0 * theta_dot > 0.0)

    return policy


def mountain_car_pump(left_first: int):
    """Push left for `left_first` steps (to hit the left wall), then along the velocity."""

    def policy(s, t, rng):
        if t < left_first:
            return 0
        return 2 if s[1] >= 0.0 else 0

    return policy


def mountain_car_continuous_pump(scale: float, left_first: int, noise: float):
    """Push left with `-scale` for `left_first` steps, then `scale` along the velocity, plus
    uniform noise of half-width `noise`; `scale > 1` gives out-of-bounds actions."""

    def policy(s, t, rng):
        base = -scale if t < left_first else (scale if s[1] >= 0.0 else -scale)
        return [float(base + rng.uniform(-noise, noise))]

    return policy


def pendulum_pump(scale: float):
    """Torque along the angular velocity (energy pumping), `scale` beyond the bounds."""
    return lambda s, t, rng: [float(scale * np.sign(s[1]) if s[1] != 0.0 else scale)]


def acrobot_pump(s, t, rng):
    """Torque against the angular velocity of the first link (it pumps energy into the
    swing), with 10% random actions."""
    if rng.random() < 0.1:
        return int(rng.integers(3))
    return 0 if s[2] >= 0.0 else 2


# --- environments ---------------------------------------------------------------------------

ENVS = {
    "cartpole.json": (
        "CartPole-v1",
        "state: tuple of Python floats -> float64; observation float32",
        [
            ("random", 0, random_discrete(2), 500, 3),
            ("random", 1, random_discrete(2), 500, 0),
            ("balance_then_random", 2, cartpole_balance(0.1, until=120), 500, 0),
            ("balance_to_time_limit", 3, cartpole_balance(0.1), 500, 0),
        ],
    ),
    "pendulum.json": (
        "Pendulum-v1",
        "state float64; actions float64, uniform in [-3, 3) or +-2.5 (clipped to [-2, 2])",
        [
            ("random_wide", 0, random_box(-3.0, 3.0), 200, 0),
            ("random_wide", 1, random_box(-3.0, 3.0), 200, 0),
            ("pump_out_of_bounds", 2, pendulum_pump(2.5), 200, 0),
        ],
    ),
    "mountain_car.json": (
        "MountainCar-v0",
        "state: tuple of numpy float64 (velocity int 0 after the left wall); observation float32",
        [
            ("random", 0, random_discrete(3), 200, 0),
            ("random", 1, random_discrete(3), 200, 0),
            ("pump", 2, mountain_car_pump(0), 200, 0),
            ("left_wall_then_pump", 3, mountain_car_pump(60), 200, 0),
        ],
    ),
    "mountain_car_continuous.json": (
        "MountainCarContinuous-v0",
        "state float32 after the first step (float64 after reset); actions float64",
        [
            ("random_wide", 0, random_box(-2.0, 2.0), 250, 0),
            ("random_wide", 1, random_box(-1.5, 1.5), 250, 0),
            ("pump_out_of_bounds", 2, mountain_car_continuous_pump(1.6, 0, 0.3), 250, 0),
            ("left_wall_then_pump_in_bounds", 3, mountain_car_continuous_pump(0.7, 40, 0.29), 250, 0),
        ],
    ),
    "acrobot.json": (
        "Acrobot-v1",
        "state float64 (float32 values after reset); observation float32",
        [
            ("pump", 0, acrobot_pump, 500, 0),
            ("random", 1, random_discrete(3), 250, 0),
            ("random", 2, random_discrete(3), 250, 0),
        ],
    ),
}


def dump(doc: dict) -> str:
    """JSON with one line per run: compact, yet diffs stay readable."""
    head = {k: v for k, v in doc.items() if k != "runs"}
    lines = ["{"]
    for k, v in head.items():
        lines.append(f"{json.dumps(k)}: {json.dumps(v)},")
    lines.append('"runs": [')
    runs = [json.dumps(r, separators=(",", ":")) for r in doc["runs"]]
    lines.append(",\n".join(runs))
    lines.append("]")
    lines.append("}")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output directory")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for file, (env_id, note, runs) in ENVS.items():
        env = gym.make(env_id)
        doc = {
            "env_id": env_id,
            "max_episode_steps": env.spec.max_episode_steps,
            "gymnasium_version": gym.__version__,
            "numpy_version": np.__version__,
            "python_version": platform.python_version(),
            "note": note,
            "runs": [record_run(env, *run) for run in runs],
        }
        env.close()
        text = dump(doc)
        (args.out / file).write_text(text)
        summary = ", ".join(
            f"{r['name']}/{r['seed']}: {len(r['actions'])} steps"
            + (" terminated" if r["terminated"][-1] else "")
            + (" truncated" if r["truncated"][-1] else "")
            for r in doc["runs"]
        )
        print(f"{file}: {len(text) / 1024:.1f} KiB; {summary}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
