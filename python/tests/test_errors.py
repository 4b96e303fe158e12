"""Bad input gets a Python exception that says what is wrong, never a crash."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import gpstps


def test_unknown_environment() -> None:
    with pytest.raises(ValueError, match=r"unknown environment `cranes`.*crane"):
        gpstps.make("cranes")


def test_bad_settings_name_the_field() -> None:
    with pytest.raises(ValueError, match="settingg"):
        gpstps.make("crane", settingg=2)
    with pytest.raises(ValueError, match="setting"):
        gpstps.make("crane", setting=7)
    with pytest.raises(ValueError, match="inner"):
        gpstps.make("observation_noise", std=0.1)
    with pytest.raises(ValueError, match="keep"):
        gpstps.make("drop_dims", keep=[9], inner="CartPole-v1")
    with pytest.raises(ValueError, match="render"):
        gpstps.make("crane", render_mode="human")


def test_bad_actions() -> None:
    env = gpstps.make("crane")
    env.reset(seed=0)
    for action in [2, -1, "grasp", 0.5]:
        with pytest.raises(ValueError, match="action"):
            env.step(action)
    pendulum = gpstps.make("Pendulum-v1")
    pendulum.reset(seed=0)
    with pytest.raises(ValueError, match="numbers"):
        pendulum.step([0.1, 0.2])
    with pytest.raises(ValueError, match="finite"):
        pendulum.step([np.nan])
    pendulum.step(np.array([0.5], dtype=np.float32))


def test_episodes_out_of_order() -> None:
    env = gpstps.make("counter", terminate_after=2)
    with pytest.raises(gpstps.GpstpsError, match="reset first"):
        env.step(0)
    env.reset(seed=0)
    env.step(0)
    assert env.step(1)[2]
    with pytest.raises(gpstps.GpstpsError, match="episode 0 has ended"):
        env.step(0)
    env.reset(seed=0)
    env.step(0)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=2**64)


def test_non_finite_reward_names_the_tick() -> None:
    env = gpstps.make("counter", nan_at=3)
    env.reset(seed=0)
    for _ in range(3):
        env.step(0)
    with pytest.raises(gpstps.GpstpsError, match=r"episode 0, tick 3: .*non-finite reward"):
        env.step(0)
    with pytest.raises(gpstps.GpstpsError, match="has ended"):
        env.step(0)


def test_bad_agent_files(tmp_path: Path, learned: Path) -> None:
    with pytest.raises(OSError, match="nothing.json"):
        gpstps.load(tmp_path / "nothing.json")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": 2, "method": "x"}))
    with pytest.raises(ValueError, match="bad.json"):
        gpstps.load(bad)
    agent = gpstps.load(learned / "policies" / "gpstps-seed0.json")
    with pytest.raises(ValueError, match="episodes"):
        agent.evaluate(episodes=0)
    with pytest.raises(ValueError, match="seed"):
        agent.evaluate(seed=-2)
    with pytest.raises(ValueError, match="observation"):
        agent.evaluate(env=gpstps.make("CartPole-v1"))
    with pytest.raises(TypeError, match="gpstps environment"):
        import gymnasium as gym

        agent.evaluate(env=gym.make("CartPole-v1"))


def test_damaged_results(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        gpstps.results(tmp_path / "missing")
    (tmp_path / "curves.csv").write_text(
        "method,seed,iteration,episodes,mean_return,mean_decisions,mean_ticks\ngpstps,0,0,10,NaN,1,1\n"
    )
    with pytest.raises(ValueError, match="curves.csv"):
        gpstps.results(tmp_path)
