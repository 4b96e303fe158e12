"""gpstps in Python: Gaussian process self-triggered policy search.

- `gpstps.make(name, **settings)` (or `gymnasium.make("gpstps/<name>", ...)`): every
  registered Rust task and wrapper as a Gymnasium environment;
- `gpstps.SelfTriggered(env, tau_max)`: the self-triggered view, one action a strategy and a
  duration, one step a segment run by the Rust engine's gate;
- `gpstps.load(path)`: a saved agent that acts (`act`) and is evaluated as `stps eval` does
  (`evaluate`);
- `gpstps.results(dir)`: a results folder's curves, evaluations and summary;
- `python -m gpstps ...`: the `stps` command line.
"""

from __future__ import annotations

import gymnasium as _gym

from . import _gpstps
from ._agent import Agent, load
from ._env import GpstpsEnv, envs, make
from ._results import CURVE_DTYPE, EVAL_DTYPE, results
from ._wrapper import SelfTriggered

GpstpsError = _gpstps.GpstpsError
__version__ = _gpstps.__version__

__all__ = [
    "Agent",
    "CURVE_DTYPE",
    "EVAL_DTYPE",
    "GpstpsEnv",
    "GpstpsError",
    "SelfTriggered",
    "envs",
    "load",
    "make",
    "register_envs",
    "results",
]


def register_envs() -> None:
    """Register every gpstps environment with Gymnasium as `gpstps/<name>` (done on import):
    `gymnasium.make("gpstps/crane", setting=2)`."""
    for name, _description, _defaults in envs():
        env_id = f"gpstps/{name}"
        if env_id not in _gym.registry:
            _gym.register(id=env_id, entry_point="gpstps._env:GpstpsEnv", kwargs={"name": name})


register_envs()
