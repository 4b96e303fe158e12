"""Saved agents (`policies/<method>-seed<k>.json`) acting and evaluated in Python."""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple, Union

import gymnasium as gym
import numpy as np

from . import _gpstps
from ._env import GpstpsEnv

__all__ = ["Agent", "load"]


def _task_of(env: Union[None, str, gym.Env]) -> Optional[str]:
    if env is None:
        return None
    if isinstance(env, str):
        return GpstpsEnv(env).spec_json()
    inner: Any = env
    while isinstance(inner, gym.Wrapper):
        inner = inner.env
    if not isinstance(inner, GpstpsEnv):
        raise TypeError(
            f"evaluate runs in the Rust engine and needs a gpstps environment, not {type(inner).__name__}"
        )
    return inner.spec_json()


class Agent:
    """A saved self-triggered agent: its action policy and its duration policy, with their
    learned state, as its run left them."""

    def __init__(self, rust: Any, path: str) -> None:
        self._rust = rust
        self.path = path

    @property
    def method(self) -> str:
        """The method that learned it."""
        return self._rust.method

    @property
    def seed_index(self) -> int:
        """The seed index of the run that learned it."""
        return self._rust.seed_index

    @property
    def tau_max(self) -> int:
        """The longest duration it chooses."""
        return self._rust.tau_max

    def seed(self, seed: int) -> None:
        """Restart the random stream that `act(..., mode="stochastic")` draws from."""
        self._rust.seed(int(seed))

    def act(self, observation: Any, mode: str = "greedy") -> Tuple[Any, int]:
        """`(action, duration)` at `observation`: `mode="greedy"` takes the most probable
        action (the mean one for continuous actions) and the rounded mean duration, as
        `stps eval` does; `"stochastic"` samples both, as training does."""
        obs = np.asarray(observation, dtype=np.float64).reshape(-1).tolist()
        return self._rust.act(obs, mode)

    def evaluate(
        self,
        env: Union[None, str, gym.Env] = None,
        episodes: Optional[int] = None,
        seed: Optional[int] = None,
        mode: str = "greedy",
    ) -> Dict[str, Any]:
        """Evaluate as `stps eval` does, with the same figures: in `env` (a gpstps
        environment or its name; default: the one it was learned in), with its run's tau_max,
        tick limit and base seed, over `episodes` (default: its run's eval_episodes) drawn with
        seed index `seed` (default: its run's). Returns `stps eval --json`'s fields."""
        if episodes is not None and (not isinstance(episodes, (int, np.integer)) or episodes < 1):
            raise ValueError(f"episodes must be an integer >= 1, not {episodes!r}")
        if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be an integer >= 0, not {seed!r}")
        return self._rust.evaluate(
            _task_of(env),
            None if episodes is None else int(episodes),
            None if seed is None else int(seed),
            mode,
        )

    def __repr__(self) -> str:
        return f"Agent({self.path!r}, method={self.method!r}, seed={self.seed_index})"


def load(path: Union[str, "os.PathLike[str]"]) -> Agent:
    """Read a saved agent (`results/<name>/policies/<method>-seed<k>.json`)."""
    path = os.fspath(path)
    return Agent(_gpstps.RustAgent.load(path), path)
