"""`gpstps.run`: a config's runs (GPSTPS, its baselines) learned by the Rust learners, on a
Rust task or on a Python Gymnasium environment, into an ordinary results folder."""

from __future__ import annotations

import json
import os
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Union

import gymnasium as gym

from . import _gpstps

__all__ = ["register_env", "run", "run_command"]

#: The exit code of a command that stopped at a checkpoint on a stop request (Ctrl-C).
EXIT_INTERRUPTED: int = _gpstps.EXIT_INTERRUPTED

EnvArgument = Union[None, str, Callable[[], gym.Env], Mapping[str, Any]]


def run_command(args: Sequence[str]) -> int:
    """Run the `stps` command line with `args` (the first is the program's name) on a worker
    thread and return its exit code. A first Ctrl-C asks it to stop at the next checkpoint
    (as `stps run` does); a second one raises KeyboardInterrupt at once (what was
    checkpointed is kept)."""
    outcome: Dict[str, Any] = {}
    # An Event, not Thread.join: a join that KeyboardInterrupt breaks can leave the thread
    # looking finished while it still runs.
    done = threading.Event()

    def work() -> None:
        try:
            outcome["code"] = _gpstps.stps(list(args))
        except BaseException as error:  # re-raised on the caller's thread
            outcome["error"] = error
        finally:
            done.set()

    threading.Thread(target=work, name="gpstps", daemon=True).start()
    try:
        while not done.wait(0.1):
            pass
    except KeyboardInterrupt:
        _gpstps.request_stop()
        print("\nstopping at the next checkpoint (Ctrl-C again to stop now)", file=sys.stderr)
        while not done.wait(0.1):
            pass
    if "error" in outcome:
        raise outcome["error"]
    return int(outcome["code"])


def register_env(name: str, factory: Callable[[], gym.Env]) -> None:
    """Make `factory` (a zero-argument callable returning a `gymnasium.Env`) the environment
    that `[env] type = "python", factory = name` makes in this process: for a config whose
    `[env]` wraps a Python environment (`decision_cost`, `observation_noise`, ...) or names
    one that cannot be imported by `module:function`."""
    if not callable(factory):
        raise TypeError(f"factory must be callable, not {type(factory).__name__}")
    _gpstps.register_env_factory(name, factory)


def _factory_name(factory: Callable[[], gym.Env]) -> str:
    module = getattr(factory, "__module__", None) or "__main__"
    name = getattr(factory, "__qualname__", None) or getattr(factory, "__name__", None)
    if name is None:
        name = type(factory).__qualname__
    return f"{module}:{name}"


def _env_table(env: EnvArgument, env_kwargs: Optional[Mapping[str, Any]]) -> Optional[Dict[str, Any]]:
    """The `[env]` table that `env` names (None: the config's own)."""
    if env is None:
        if env_kwargs:
            raise ValueError("env_kwargs needs env (a Gymnasium id)")
        return None
    if isinstance(env, str):
        table: Dict[str, Any] = {"type": "gymnasium", "id": env}
        if env_kwargs:
            table["kwargs"] = dict(env_kwargs)
        return table
    if env_kwargs:
        raise ValueError("env_kwargs goes with a Gymnasium id; a factory takes no arguments")
    if isinstance(env, Mapping):
        return dict(env)
    if isinstance(env, gym.Env):
        raise TypeError(
            "env is one environment, but a run makes one per episode thread: pass its "
            "Gymnasium id or a zero-argument function that makes it (env=lambda: MyEnv())"
        )
    if not callable(env):
        raise TypeError(
            f"env must be a Gymnasium id, a zero-argument factory or an [env] table, not "
            f"{type(env).__name__}"
        )
    name = _factory_name(env)
    register_env(name, env)
    return {"type": "python", "factory": name}


def _failures(out: Path) -> List[str]:
    summary = out / "summary.json"
    try:
        failures = json.loads(summary.read_text()).get("failures", [])
    except (OSError, ValueError):
        return []
    return [
        f"{f['method']} seed {f['seed']} (after {f.get('iterations_done', 0)} iterations): {f['error']}"
        for f in failures
    ]


def run(
    config: Union[str, os.PathLike, Mapping[str, Any]],
    env: EnvArgument = None,
    *,
    env_kwargs: Optional[Mapping[str, Any]] = None,
    out: Union[None, str, os.PathLike] = None,
    seeds: Optional[int] = None,
    base_seed: Optional[int] = None,
    threads: Optional[int] = None,
    method: Union[None, str, Iterable[str]] = None,
    overrides: Optional[Mapping[str, Any]] = None,
    shard: Optional[str] = None,
    restart: bool = False,
    quiet: bool = True,
) -> Path:
    """Run `config`'s methods and seeds, as `stps run` does, and return the results folder.

    - `config`: a TOML file, or a dict with the same schema.
    - `env`: the environment, replacing the config's `[env]`: a Gymnasium id (with
      `env_kwargs` for `gymnasium.make`), a zero-argument callable returning a
      `gymnasium.Env` (called once per episode thread; environments are reused across
      episodes and reset with each episode's seed), or an `[env]` table (`{"type": "crane",
      "setting": 2}`). None keeps the config's.
    - `out`: the results folder (default: `results/<config file's stem>`; a dict config
      needs one). A folder that holds part of the same run is resumed, byte for byte as if
      never stopped; one of another config is refused.
    - `seeds`, `base_seed`, `threads`, `method` (a name or several), `shard` ("I/N"),
      `restart`: as `stps run`'s options; `overrides`: `{"key.path": value}` as `--set`.

    A first Ctrl-C stops at the next checkpoint and raises KeyboardInterrupt (a second one
    at once); running it again resumes. A bad config raises GpstpsError naming the field.
    Runs that fail (an environment that raised: its traceback is in the message) raise
    GpstpsError naming each with its method, seed and episode, after the others are
    written.
    """
    sets: Dict[str, Any] = dict(overrides or {})
    table = _env_table(env, env_kwargs)
    if table is not None:
        sets["env"] = table
    if base_seed is not None:
        sets["base_seed"] = base_seed
    with tempfile.TemporaryDirectory(prefix="gpstps-config-") as scratch:
        if isinstance(config, Mapping):
            if out is None:
                raise ValueError("a config given as a dict needs out= (the results folder)")
            path = Path(scratch) / "config.toml"
            path.write_text(_gpstps.toml_text(json.dumps(dict(config))))
        else:
            path = Path(config)
        args: List[str] = ["gpstps.run", "run", str(path), "--yes"]
        for key, value in sets.items():
            args += ["--set", f"{key}={_gpstps.toml_text(json.dumps(value), inline=True)}"]
        if seeds is not None:
            args += ["--seeds", str(seeds)]
        if threads is not None:
            args += ["--threads", str(threads)]
        methods = [method] if isinstance(method, str) else list(method or [])
        for name in methods:
            args += ["--method", name]
        if shard is not None:
            args += ["--shard", shard]
        if restart:
            args.append("--restart")
        if quiet:
            args.append("--quiet")
        folder = Path(out) if out is not None else Path("results") / path.stem
        args += ["--out", str(folder)]
        try:
            code = run_command(args)
        except _gpstps.GpstpsError as error:
            if isinstance(config, Mapping):
                # The scratch file is gone when the caller reads this: name the dict.
                raise _gpstps.GpstpsError(str(error).replace(str(path), "the config dict (as TOML)")) from None
            raise
    if code == EXIT_INTERRUPTED:
        raise KeyboardInterrupt(
            f"stopped at a checkpoint: {folder} holds what was done; the same call resumes it"
        )
    if code == 2:
        raise _gpstps.GpstpsError(f"stps run refused its arguments {args[1:]}: see the message above")
    if code != 0:
        failures = _failures(folder)
        detail = "\n".join(failures) if failures else "see the messages above"
        raise _gpstps.GpstpsError(f"runs in {folder} failed (the others are written):\n{detail}")
    return folder
