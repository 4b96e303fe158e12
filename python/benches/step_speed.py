"""Steps per second of a Rust task stepped from Python (`gpstps.make`) against Gymnasium's
own Python implementation of the same task, side by side in one process, with the same
pre-drawn actions. Time is this process's CPU time (user + system, `time.process_time`), so
other load on the machine counts less than in wall time.

Run: python python/benches/step_speed.py [STEPS]"""

import sys
import time

import gymnasium as gym
import numpy as np

import gpstps


def steps_per_second(env, actions) -> float:
    env.reset(seed=0)
    start = time.process_time()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return len(actions) / (time.process_time() - start)


def main() -> None:
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 200_000
    print(f"{'task':14} {'gymnasium (Python)':>20} {'gpstps.make (Rust)':>20} {'ratio':>7}")
    for name in ["CartPole-v1", "Pendulum-v1"]:
        ours = gpstps.make(name)
        theirs = gym.make(name).unwrapped  # without the checker wrappers gymnasium.make adds
        ours.action_space.seed(1)
        actions = [ours.action_space.sample() for _ in range(steps)]
        if isinstance(ours.action_space, gym.spaces.Box):
            theirs_actions = [a.astype(np.float32) for a in actions]
        else:
            theirs_actions = actions
        # Interleaved rounds, best of three each, so that both see the same machine.
        rust, python = [], []
        for _ in range(3):
            python.append(steps_per_second(theirs, theirs_actions))
            rust.append(steps_per_second(ours, actions))
        print(f"{name:14} {max(python):>20,.0f} {max(rust):>20,.0f} {max(rust) / max(python):>7.2f}")


if __name__ == "__main__":
    main()
