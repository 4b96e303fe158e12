"""The self-triggered view of a gpstps task: one action is a strategy and a duration."""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ._env import GpstpsEnv

__all__ = ["SelfTriggered"]

# Wrappers that `gymnasium.make` adds and that do not change what a step does: the
# segment runs on the task beneath them.
_PASS_THROUGH = ("OrderEnforcing", "PassiveEnvChecker", "EnvChecker")


def _gpstps_env(env: gym.Env) -> GpstpsEnv:
    inner: Any = env
    while isinstance(inner, gym.Wrapper):
        if type(inner).__name__ not in _PASS_THROUGH:
            raise TypeError(
                f"SelfTriggered runs segments on the gpstps task itself; {type(inner).__name__} "
                "lies between them and would be bypassed: wrap the task first, then add it"
            )
        inner = inner.env
    if not isinstance(inner, GpstpsEnv):
        raise TypeError(
            f"SelfTriggered needs a gpstps environment (gpstps.make or gymnasium.make('gpstps/...')), "
            f"not {type(inner).__name__}: its segments run in the Rust engine's gate"
        )
    return inner


class SelfTriggered(gym.Env):
    """The self-triggered view of a gpstps task, for any agent: an environment of its own
    whose steps are segments of the task's ticks (`task` is the task, `unwrapped` this view).

    An action is `(strategy, duration)`: the task's own action, held for `duration` ticks in
    `1..=tau_max` by the Rust engine's gate (the task is told where in its segment each tick
    lies, as in a gpstps run). One `step` runs the whole segment, fewer ticks when the episode
    ends first, and returns the segment's summed reward; `info` holds `ticks` (run in this
    segment), `duration`, `decisions` (segments opened this episode) and `episode_ticks`.

    The action space is `Tuple((task's action space, Discrete(tau_max, start=1)))`. With
    `flat=True` (discrete tasks only) it is `Discrete(n * tau_max)`, action `k` being strategy
    `k // tau_max` for `k % tau_max + 1` ticks: the form SB3's PPO and DQN take.
    """

    metadata = {"render_modes": []}

    def __init__(self, env: gym.Env, tau_max: int, flat: bool = False) -> None:
        if not (isinstance(tau_max, (int, np.integer)) and tau_max >= 1):
            raise ValueError(f"tau_max must be an integer >= 1, not {tau_max!r}")
        self.tau_max = int(tau_max)
        self._task = _gpstps_env(env)
        task_space = self._task.action_space
        self.flat = flat
        if flat:
            if not isinstance(task_space, spaces.Discrete):
                raise ValueError("flat=True needs a discrete task; this one's actions are a Box")
            self._strategies = int(task_space.n)
            self.action_space = spaces.Discrete(self._strategies * self.tau_max)
        else:
            self.action_space = spaces.Tuple((task_space, spaces.Discrete(self.tau_max, start=1)))
        self.observation_space = self._task.observation_space
        self.render_mode = None
        self.task = env

    def split(self, action: Any) -> Tuple[Any, int]:
        """`(strategy, duration)` of an action of this wrapper's space."""
        if self.flat:
            k = int(action)
            if not 0 <= k < self._strategies * self.tau_max:
                raise ValueError(f"action {action} is outside 0..{self._strategies * self.tau_max}")
            return k // self.tau_max, k % self.tau_max + 1
        try:
            strategy, duration = action
        except (TypeError, ValueError):
            raise ValueError(f"action {action!r} is not a pair (strategy, duration)") from None
        return strategy, int(duration)

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        super().reset(seed=seed)
        return self.task.reset(seed=seed, options=options)

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        strategy, duration = self.split(action)
        task = self._task
        observation, reward, terminated, truncated, ticks, decisions = task._rust.step_segment(
            task._action(strategy), duration, self.tau_max
        )
        info = {
            "ticks": ticks,
            "duration": duration,
            "decisions": decisions,
            "episode_ticks": task._rust.tick,
        }
        return observation, reward, terminated, truncated, info
