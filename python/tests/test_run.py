"""`gpstps.run`: Python environments learned by the Rust learners, written to ordinary results
folders; determinism, kill and resume, and the errors a bad environment gets."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import gymnasium as gym
import numpy as np
import pytest

import gpstps

HERE = Path(__file__).resolve().parent


class Beacon(gym.Env):
    """A toy task where holding a choice pays: a beacon whose side (the strategy to pick)
    flips every 8 ticks; the observation is the phase of that cycle as sin/cos. Reward 1 for
    the right side, 0 otherwise, for 24 ticks; with a decision cost, a policy that decides
    at every tick (fixed duration 1) pays it 24 times."""

    metadata = {"render_modes": []}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)
        self.action_space = gym.spaces.Discrete(2)
        self.tick = 0
        self.offset = 0

    def _observation(self) -> np.ndarray:
        angle = 2 * np.pi * ((self.tick + self.offset) % 16) / 16
        return np.array([np.sin(angle), np.cos(angle)])

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        self.tick = 0
        self.offset = int(self.np_random.integers(16))
        return self._observation(), {}

    def step(self, action):
        side = 0 if (self.tick + self.offset) % 16 < 8 else 1
        reward = 1.0 if int(action) == side else 0.0
        self.tick += 1
        return self._observation(), reward, False, self.tick >= 24, {}


class RaisesOnReset(Beacon):
    """Beacon whose `RAISE_AT`-th reset in this process (counted from 1) raises."""

    RESETS = 0
    RAISE_AT = 0

    def reset(self, *, seed=None, options=None):
        RaisesOnReset.RESETS += 1
        if RaisesOnReset.RESETS == RaisesOnReset.RAISE_AT:
            raise ZeroDivisionError("the beacon's battery is flat")
        return super().reset(seed=seed)


class NanReward(Beacon):
    def step(self, action):
        obs, _, terminated, truncated, info = super().step(action)
        return obs, float("nan") if self.tick == 5 else 0.0, terminated, truncated, info


class ShortObservation(Beacon):
    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        return obs[:1], reward, terminated, truncated, info


class MultiDiscreteActions(Beacon):
    def __init__(self) -> None:
        super().__init__()
        self.action_space = gym.spaces.MultiDiscrete([2, 2])


class SlowBeacon(Beacon):
    """Beacon at a millisecond a tick, so that a run lasts long enough to be interrupted."""

    def step(self, action):
        time.sleep(0.001)
        return super().step(action)


class NotAnEnv:
    """Has neither spaces nor reset."""


def config(seeds: int = 2, iterations: int = 4, factory: str = "test_run:Beacon") -> Dict[str, Any]:
    """GPSTPS with the defaults on a Python env behind a decision cost, and fixed duration 1."""
    return {
        "seeds": seeds,
        "iterations": iterations,
        "episodes_per_iteration": 10,
        "eval_episodes": 10,
        "tau_max": 4,
        "fixed_durations": [1],
        "env": {"type": "decision_cost", "cost": 0.5, "inner": {"type": "python", "factory": factory}},
        "methods": [
            {
                "name": "gpstps",
                "action": {"type": "gp_categorical"},
                "duration": {"type": "gp_duration"},
                "learner": {"type": "advantage"},
            }
        ],
    }


def greedy(out: Path) -> Dict[str, List[float]]:
    ev = gpstps.results(out)["eval"]
    rows = ev[ev["mode"] == "greedy"]
    return {m: rows[rows["method"] == m]["mean_return"].tolist() for m in dict.fromkeys(rows["method"])}


#: The files of a results folder that say what was learned (the manifest and the logs also
#: hold times).
LEARNED = ["curves.csv", "eval.csv", "summary.json"]


def learned_bytes(out: Path) -> Dict[str, bytes]:
    files = {name: (out / name).read_bytes() for name in LEARNED}
    for path in sorted((out / "policies").glob("*.json")):
        files[f"policies/{path.name}"] = path.read_bytes()
    return files


def test_gpstps_learns_a_python_env_better_than_fixed_duration_1(tmp_path: Path) -> None:
    out = gpstps.run(config(), out=tmp_path / "beacon", threads=1)
    returns = greedy(out)
    assert set(returns) == {"gpstps", "gpps-d1"}
    gpstps_mean, d1_mean = np.mean(returns["gpstps"]), np.mean(returns["gpps-d1"])
    assert gpstps_mean > d1_mean, returns
    summary = gpstps.results(out)["summary"]
    assert summary is not None


def test_runs_are_identical_across_thread_counts(tmp_path: Path) -> None:
    one = gpstps.run(config(iterations=2), out=tmp_path / "one", threads=1)
    two = gpstps.run(config(iterations=2), out=tmp_path / "two", threads=2)
    assert learned_bytes(one) == learned_bytes(two)


def test_a_gymnasium_id_and_a_factory_name_the_env(tmp_path: Path) -> None:
    base = config(seeds=1, iterations=1)
    base["methods"][0]["action"] = {"type": "gp_continuous"}
    base["fixed_durations"] = []
    out = gpstps.run(base, env="Pendulum-v1", out=tmp_path / "pendulum")
    text = (out / "config.toml").read_text()
    assert 'type = "gymnasium"' in text and 'id = "Pendulum-v1"' in text
    assert greedy(out)["gpstps"][0] < 0.0

    local = gpstps.run(config(seeds=1, iterations=1), env=lambda: Beacon(), out=tmp_path / "lambda")
    assert "<lambda>" in (local / "config.toml").read_text()


def test_a_killed_run_resumes_byte_identically(tmp_path: Path) -> None:
    whole = gpstps.run(config(iterations=3), out=tmp_path / "whole", threads=1)
    killed = tmp_path / "killed"
    script = (
        "import gpstps, test_run\n"
        f"gpstps.run(test_run.config(iterations=3), out={str(killed)!r}, threads=1)\n"
    )
    env = dict(os.environ, GPSTPS_PAUSE_AT="iteration:4")
    child = subprocess.Popen(
        [sys.executable, "-c", script], cwd=HERE, env=env, stderr=subprocess.PIPE, text=True
    )
    assert child.stderr is not None
    deadline = time.monotonic() + 120
    for line in child.stderr:
        if "paused at iteration" in line or time.monotonic() > deadline:
            break
    child.send_signal(signal.SIGKILL)
    child.wait()
    assert not (killed / "eval.csv").exists(), "the run ended before it was killed"
    resumed = gpstps.run(config(iterations=3), out=killed, threads=1)
    assert learned_bytes(resumed) == learned_bytes(whole)


def test_ctrl_c_stops_at_a_checkpoint_and_the_same_call_resumes(tmp_path: Path) -> None:
    slow = config(seeds=1, iterations=6, factory="test_run:SlowBeacon")
    whole = gpstps.run(slow, out=tmp_path / "whole", threads=1)
    stopped = tmp_path / "stopped"
    script = (
        "import gpstps, test_run\n"
        "config = test_run.config(seeds=1, iterations=6, factory='test_run:SlowBeacon')\n"
        f"gpstps.run(config, out={str(stopped)!r}, threads=1)\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-c", script], cwd=HERE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 120
    while not list(stopped.glob("runs/*/iter-*.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    child.send_signal(signal.SIGINT)
    _, stderr = child.communicate(timeout=120)
    assert child.returncode != 0, stderr
    assert "stopping at the next checkpoint" in stderr, stderr
    assert "KeyboardInterrupt: stopped at a checkpoint" in stderr, stderr
    assert not (stopped / "eval.csv").exists()
    resumed = gpstps.run(slow, out=stopped, threads=1)
    assert learned_bytes(resumed) == learned_bytes(whole)


def test_an_env_that_raises_fails_its_run_with_the_traceback(tmp_path: Path) -> None:
    counting = config(seeds=1, iterations=2, factory="test_run:RaisesOnReset")
    counting["fixed_durations"] = []
    RaisesOnReset.RESETS, RaisesOnReset.RAISE_AT = 0, 0
    gpstps.run(counting, out=tmp_path / "count", threads=1)
    one_run = RaisesOnReset.RESETS

    two = dict(counting, seeds=2)
    RaisesOnReset.RESETS, RaisesOnReset.RAISE_AT = 0, one_run + 3
    with pytest.raises(gpstps.GpstpsError) as raised:
        gpstps.run(two, out=tmp_path / "raises", threads=1)
    message = str(raised.value)
    assert "gpstps seed 1" in message, message
    assert "ZeroDivisionError: the beacon's battery is flat" in message, message
    assert "Traceback" in message and "test_run.py" in message, message
    assert "episode" in message, message
    # The run of seed 0 is written.
    assert (tmp_path / "raises" / "policies" / "gpstps-seed0.json").exists()


@pytest.mark.parametrize(
    "factory, expected",
    [
        ("test_run:NanReward", "reward"),
        ("test_run:ShortObservation", "observation"),
        ("test_run:MultiDiscreteActions", "neither Discrete nor Box"),
        ("test_run:NotAnEnv", "not a gymnasium.Env"),
        ("test_run:NoSuchThing", "has no `NoSuchThing`"),
        ("no_such_module:make", "cannot import `no_such_module`"),
        ("just-a-name", "not `module:function`"),
    ],
)
def test_bad_environments_get_clear_errors(tmp_path: Path, factory: str, expected: str) -> None:
    with pytest.raises(gpstps.GpstpsError) as raised:
        gpstps.run(config(seeds=1, iterations=1, factory=factory), out=tmp_path / "bad", threads=1)
    assert expected in str(raised.value), str(raised.value)


def test_bad_arguments_get_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="one environment"):
        gpstps.run(config(), env=Beacon(), out=tmp_path / "x")
    with pytest.raises(ValueError, match="needs out="):
        gpstps.run(config())
    with pytest.raises(ValueError, match="TOML"):
        gpstps.run(dict(config(), name=None), out=tmp_path / "x")
    with pytest.raises(gpstps.GpstpsError, match="iterations"):
        gpstps.run(dict(config(), iterations="many"), out=tmp_path / "x")


def test_python_m_gpstps_runs_a_gymnasium_config(tmp_path: Path) -> None:
    toml = tmp_path / "cartpole.toml"
    toml.write_text(
        "seeds = 1\niterations = 1\nepisodes_per_iteration = 5\neval_episodes = 5\ntau_max = 2\n"
        '[env]\ntype = "gymnasium"\nid = "CartPole-v1"\n'
        '[[methods]]\nname = "gpstps"\naction = { type = "gp_binary" }\n'
        'duration = { type = "gp_duration" }\nlearner = { type = "advantage" }\n'
    )
    done = subprocess.run(
        [sys.executable, "-m", "gpstps", "run", str(toml), "--out", str(tmp_path / "out"), "--quiet"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert greedy(tmp_path / "out")["gpstps"][0] > 0.0
