"""Shared fixtures: the `stps` binary the Python package is compared with, and a small
results folder learned by it."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any, Dict, List

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: The settings each wrapper is checked with (the tasks build with their defaults).
WRAPPER_SETTINGS: Dict[str, Dict[str, Any]] = {
    "observation_noise": {"std": 0.3, "inner": "crane"},
    "quantise": {"step": [0.5, 0.25, 1.0], "inner": "Pendulum-v1"},
    "drop_dims": {"keep": [0, 2], "inner": "CartPole-v1"},
    "sample_and_hold": {"every": 2, "inner": {"type": "observation_noise", "std": 0.1, "inner": "CartPole-v1"}},
    "decision_cost": {"cost": 0.5, "inner": {"type": "crane", "setting": 2}},
}


def stps_binary() -> Path:
    """`GPSTPS_STPS`, else the workspace's built `stps` (test, then release build)."""
    named = os.environ.get("GPSTPS_STPS")
    candidates = [Path(named)] if named else [ROOT / "target/debug/stps", ROOT / "target/release/stps"]
    for path in candidates:
        if path.is_file() and os.access(path, os.X_OK):
            return path
    raise RuntimeError(
        f"no stps binary at {', '.join(map(str, candidates))}: build it (cargo build --release "
        "--bin stps) or set GPSTPS_STPS"
    )


@pytest.fixture(scope="session")
def stps() -> Path:
    return stps_binary()


def run_stps(stps: Path, *args: str, cwd: Path = ROOT) -> str:
    done = subprocess.run([str(stps), *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        raise AssertionError(f"stps {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(value)


def env_toml(name: str, settings: Dict[str, Any]) -> str:
    """An `[env]` table naming `name` with `settings` (wrappers' `inner` as an inline table)."""
    def expand(settings: Dict[str, Any]) -> Dict[str, Any]:
        out = {}
        for k, v in settings.items():
            if k == "inner" and isinstance(v, str):
                v = {"type": v}
            if k == "inner":
                v = {"type": v["type"], **expand({kk: vv for kk, vv in v.items() if kk != "type"})}
            out[k] = v
        return out

    lines = ["[env]", f"type = {json.dumps(name)}"]
    lines += [f"{k} = {toml_value(v)}" for k, v in expand(settings).items()]
    return "\n".join(lines) + "\n"


SMALL_CONFIG = """
seeds = 2
iterations = 3
episodes_per_iteration = 10
eval_episodes = 30
tau_max = 6

[env]
type = "crane"
setting = 1

[[methods]]
name = "gpstps"

[methods.action]
type = "gp_binary"
[methods.action.gp]
inducing_points = 5
kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] }

[methods.duration]
type = "gp_duration"
input = "state_action"
prior_mean = 3.5
[methods.duration.gp]
inducing_points = 5
noise_floor = 0.3
kernel = { type = "se_ard", variance = 1.0, lengthscales = [1.0] }

[methods.learner]
type = "variational"
transform = { type = "reps", epsilon = 0.8 }
"""


@pytest.fixture(scope="session")
def learned(stps: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A results folder of a short GPSTPS run on the crane (2 seeds, 3 iterations)."""
    base = tmp_path_factory.mktemp("learned")
    config = base / "small.toml"
    config.write_text(SMALL_CONFIG)
    out = base / "results"
    run_stps(stps, "run", str(config), "--out", str(out), "--quiet", "--threads", "1")
    return out


def lines_of(output: str) -> List[Dict[str, Any]]:
    return [json.loads(line) for line in output.splitlines() if line.strip()]
