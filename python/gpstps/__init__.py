"""gpstps in Python: Gaussian process self-triggered policy search.

- `gpstps.make(name, **settings)` (or `gymnasium.make("gpstps/<name>", ...)`): every
  registered Rust task and wrapper as a Gymnasium environment;
- `gpstps.SelfTriggered(env, tau_max)`: the self-triggered view, one action a strategy and a
  duration, one step a segment run by the Rust engine's gate;
- `gpstps.load(path)`: a saved agent that acts (`act`) and is evaluated as `stps eval` does
  (`evaluate`);
- `gpstps.results(dir)`: a results folder's curves, evaluations and summary;
- `gpstps.run(config, env=...)`: a config's methods learned by the Rust learners, on a Rust
  task or on a Python Gymnasium environment, into a results folder (`gpstps.register_env`
  names a Python environment for a config that wraps it);
- `python -m gpstps ...`: the `stps` command line.
"""

from __future__ import annotations

import gymnasium as _gym

from . import _gpstps
from ._agent import Agent, load
from ._env import GpstpsEnv, envs, make
from ._results import CURVE_DTYPE, EVAL_DTYPE, results
from ._run import register_env, run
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
    "register_env",
    "register_envs",
    "results",
    "run",
]


def register_envs() -> None:
    """Register every gpstps environment with Gymnasium as `gpstps/<name>` (done on import):
    `gymnasium.make("gpstps/crane", setting=2)`."""
    for name, _description, _defaults in envs():
        env_id = f"gpstps/{name}"
        if env_id not in _gym.registry:
            _gym.register(id=env_id, entry_point="gpstps._env:GpstpsEnv", kwargs={"name": name})


register_envs()
