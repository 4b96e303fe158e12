"""Every registered Rust task, and every wrapper around one, as a Gymnasium environment."""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _gpstps

__all__ = ["GpstpsEnv", "make", "envs", "settings_json"]

_SEED_LIMIT = 2**64


def _normalise(settings: Dict[str, Any]) -> Dict[str, Any]:
    """Settings as their JSON form: a wrapper's `inner` may name a task by its type alone
    (`inner="crane"`), at any depth, and numpy numbers and arrays become plain ones."""
    out: Dict[str, Any] = {}
    for key, value in settings.items():
        if key == "inner" and isinstance(value, str):
            value = {"type": value}
        if key == "inner" and isinstance(value, dict):
            value = _normalise(value)
        out[key] = _plain(value)
    return out


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def settings_json(name: str, settings: Dict[str, Any]) -> str:
    """The JSON form of environment `name` with `settings`: what a config's `[env]` table holds."""
    return json.dumps({"type": name, **_normalise(settings)})


def envs() -> List[Tuple[str, str, bool]]:
    """Every registered environment: `(name, description, builds_without_settings)`.
    Wrappers (`observation_noise`, `decision_cost`, ...) need their settings and `inner`."""
    return [tuple(e) for e in _gpstps.registered_envs()]  # type: ignore[misc]


class GpstpsEnv(gym.Env):
    """A registered Rust task (or wrapper) as a Gymnasium environment.

    Each `step` is one tick, its own segment of one tick, through the engine's gate: the
    trajectory is `stps rollout`'s for the same actions. `reset(seed=s)` resets the task
    with seed `s` (`stps rollout --seed s`); `reset()` without a seed draws the task's seed
    from the generator the last seeded reset started. Terminated and truncated are the
    task's own, kept apart. Observations are float64 vectors (every one finite); actions are `Discrete(n)` or a
    float64 `Box` (the task clips continuous actions, as Gymnasium's do).
    """

    metadata = {"render_modes": []}

    def __init__(self, name: str, render_mode: Optional[str] = None, **settings: Any) -> None:
        if render_mode is not None:
            raise ValueError(f"gpstps environments do not render (render_mode={render_mode!r})")
        self.render_mode = None
        self.name = name
        self.settings = _normalise(settings)
        self._rust = _gpstps.RustEnv(settings_json(name, settings))
        dim = self._rust.observation_dim
        # The engine refuses observations that are not finite, so every observation lies
        # within the finite float64 range.
        largest = np.finfo(np.float64).max
        self.observation_space = spaces.Box(-largest, largest, shape=(dim,), dtype=np.float64)
        kind, first, second = self._rust.action_space
        if kind == "discrete":
            self.action_space = spaces.Discrete(first)
        else:
            self.action_space = spaces.Box(
                np.asarray(first, dtype=np.float64), np.asarray(second, dtype=np.float64), dtype=np.float64
            )
        self.action_names: List[str] = self._rust.action_names

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        if seed is not None and not (isinstance(seed, (int, np.integer)) and 0 <= seed < _SEED_LIMIT):
            raise ValueError(f"seed {seed!r} is not an integer in 0..2**64")
        super().reset(seed=None if seed is None else int(seed))
        if seed is None:
            task_seed = int(self.np_random.integers(0, _SEED_LIMIT, dtype=np.uint64))
        else:
            task_seed = int(seed)
        observation = self._rust.reset(task_seed)
        return observation, {"task_seed": task_seed}

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        observation, reward, terminated, truncated = self._rust.step(self._action(action))
        return observation, reward, terminated, truncated, {}

    def _action(self, action: Any) -> Any:
        if isinstance(self.action_space, spaces.Discrete):
            return action
        return np.asarray(action, dtype=np.float64).reshape(-1).tolist()

    def set_state(self, state: Any) -> None:
        """Set the task's full internal state after a reset (`stps rollout --init-state`)."""
        self._rust.set_state([float(x) for x in state])

    def state(self) -> Optional[List[float]]:
        """The task's full internal state, if it exposes it."""
        return self._rust.state()

    def describe(self) -> str:
        """The task's one-line description."""
        return self._rust.describe()

    def spec_json(self) -> str:
        """The task's settings as JSON, every default filled in."""
        return self._rust.spec_json()


def make(name: str, **settings: Any) -> GpstpsEnv:
    """The registered environment `name` with `settings` (a config's `[env]` table less
    `type`): `make("crane", setting=2)`, `make("observation_noise", std=0.3, inner="crane")`.
    Bad settings raise ValueError naming the field."""
    return GpstpsEnv(name, **settings)
