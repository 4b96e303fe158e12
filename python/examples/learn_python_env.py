"""GPSTPS learning a task written in Python: a Gymnasium environment defined here, learned by
the Rust learners through `gpstps.run`, against fixed durations 1, 2 and 4, with the defaults
only (the task, the policy types and the learner).

The task: a room heated or left to cool; the thermometer reads to the nearest degree; the
reward is minus the distance from 20 degrees, less 0.3 for every decision (the `decision_cost`
wrapper, which wraps a Python environment as it wraps a Rust one). Deciding at every tick pays
the cost 96 times an episode; holding a choice for a while is what self-triggering learns.

Run: python python/examples/learn_python_env.py [OUT_DIR]"""

from __future__ import annotations

import sys
from typing import Any, Dict, Optional

import gymnasium as gym
import numpy as np

import gpstps


class Room(gym.Env):
    """A room at `temperature` degrees: heating adds 0.5 a tick, the outside (5 degrees)
    takes 3% of the difference a tick, a draught adds noise; 96 ticks an episode."""

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-10.0, 50.0, shape=(1,), dtype=np.float64)
        self.action_space = gym.spaces.Discrete(2)  # 0: idle, 1: heat
        self.temperature = 15.0
        self.tick = 0

    def _observation(self) -> np.ndarray:
        return np.array([np.round(self.temperature)])

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        self.temperature = float(self.np_random.uniform(10.0, 25.0))
        self.tick = 0
        return self._observation(), {}

    def step(self, action):
        heat = 0.5 if int(action) == 1 else 0.0
        draught = float(self.np_random.normal(0.0, 0.1))
        self.temperature += heat - 0.03 * (self.temperature - 5.0) + draught
        self.tick += 1
        reward = -abs(self.temperature - 20.0)
        return self._observation(), reward, False, self.tick >= 96, {}


CONFIG = {
    "seeds": 3,
    "iterations": 10,
    "episodes_per_iteration": 20,
    "eval_episodes": 20,
    "tau_max": 8,
    "fixed_durations": [1, 2, 4],
    # "room" is registered in main(); a config run by `python -m gpstps run` would name an
    # importable factory instead: `{ type = "python", factory = "mymodule:Room" }`.
    "env": {"type": "decision_cost", "cost": 0.3, "inner": {"type": "python", "factory": "room"}},
    "methods": [
        {
            "name": "gpstps",
            "action": {"type": "gp_binary"},
            "duration": {"type": "gp_duration"},
            "learner": {"type": "advantage"},
        }
    ],
}


def main() -> None:
    out = sys.argv[1] if len(sys.argv) > 1 else "results/python-room"
    # The decision cost wraps the room: name the factory as the config does (gpstps.run(CONFIG,
    # env=Room) would replace the whole [env] table, the decision cost with it).
    gpstps.register_env("room", Room)
    folder = gpstps.run(CONFIG, out=out, quiet=False)
    evals = gpstps.results(folder)["eval"]
    greedy = evals[evals["mode"] == "greedy"]
    print(f"\n{'method':10} {'greedy return':>14} {'decisions':>10}")
    for method in dict.fromkeys(greedy["method"]):
        rows = greedy[greedy["method"] == method]
        print(f"{method:10} {rows['mean_return'].mean():>14.1f} {rows['mean_decisions'].mean():>10.1f}")


if __name__ == "__main__":
    main()
