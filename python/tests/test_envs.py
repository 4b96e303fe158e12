"""Every registered task and wrapper as a Gymnasium environment: Gymnasium's checker, the
registry's names, and trajectories equal to `stps rollout`'s."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gpstps
from conftest import WRAPPER_SETTINGS, env_toml, lines_of, run_stps

ALL = gpstps.envs()
TASKS = [name for name, _, defaults in ALL if defaults]
WRAPPERS = [name for name, _, defaults in ALL if not defaults]
CASES = [(name, {}) for name in TASKS] + [(name, WRAPPER_SETTINGS[name]) for name in WRAPPERS]


def test_the_registry_is_seen_whole(stps: Path) -> None:
    # Every name `stps envs` lists, and nothing else; every wrapper has check settings here.
    lines = run_stps(stps, "envs").splitlines()
    listed = {line.split()[0] for line in lines[1:] if line.strip() and not line.strip().startswith("defaults:")}
    assert {name for name, _, _ in ALL} == listed
    for name in ["crane", "crane-bucket", "grid-beacon", "CartPole-v1", "Pendulum-v1"]:
        assert name in TASKS
    for name in ["observation_noise", "quantise", "drop_dims", "sample_and_hold", "decision_cost"]:
        assert name in WRAPPERS
    assert set(WRAPPERS) == set(WRAPPER_SETTINGS), "a wrapper without check settings in conftest.py"


@pytest.mark.parametrize("name,settings", CASES, ids=[c[0] for c in CASES])
def test_check_env(name: str, settings: dict) -> None:
    env = gpstps.make(name, **settings)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # Advice, not a defect: Gymnasium's own Pendulum-v1 (actions in [-2, 2]) gets it too.
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space")
        check_env(env, skip_render_check=True)
    assert env.render_mode is None


@pytest.mark.parametrize("name,settings", CASES, ids=[c[0] for c in CASES])
def test_gymnasium_make(name: str, settings: dict) -> None:
    env = gym.make(f"gpstps/{name}", **settings)
    assert isinstance(env.unwrapped, gpstps.GpstpsEnv)
    obs, info = env.reset(seed=3)
    again, _ = gpstps.make(name, **settings).reset(seed=3)
    np.testing.assert_array_equal(obs, again)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and isinstance(terminated, bool) and isinstance(truncated, bool)


def step_all(env: gpstps.GpstpsEnv, actions: list) -> list:
    """Step `env` with `actions` until the episode ends; each tick as `stps rollout` prints it."""
    ticks = []
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        ticks.append({"obs": obs.tolist(), "reward": reward, "terminated": terminated, "truncated": truncated})
        if terminated or truncated:
            break
    return ticks


@pytest.mark.parametrize("name,settings", CASES, ids=[c[0] for c in CASES])
def test_trajectories_equal_stps_rollout(name: str, settings: dict, stps: Path, tmp_path: Path) -> None:
    config = tmp_path / "env.toml"
    config.write_text(env_toml(name, settings))
    for seed in [0, 7, 2**63 + 5]:
        env = gpstps.make(name, **settings)
        env.action_space.seed(seed % 2**32)
        actions = [env.action_space.sample() for _ in range(300)]
        actions = [a.tolist() if isinstance(a, np.ndarray) else int(a) for a in actions]
        env.reset(seed=seed)
        ticks = step_all(env, actions)
        actions_file = tmp_path / f"actions-{seed}.json"
        actions_file.write_text(json.dumps(actions[: len(ticks)]))
        expected = lines_of(run_stps(stps, "rollout", str(config), "--actions", str(actions_file), "--seed", str(seed)))
        assert len(ticks) > 0
        assert ticks == expected, f"{name}, seed {seed}"


def test_set_state_equals_rollout_init_state(stps: Path, tmp_path: Path) -> None:
    env = gpstps.make("crane", setting=2)
    env.reset(seed=1)
    state = [3.0] + list(env.state())[1:]
    env.set_state(state)
    actions = [0, 0, 1, 1, 1, 0, 1, 1]
    ticks = step_all(env, actions)
    config = tmp_path / "crane.toml"
    config.write_text(env_toml("crane", {"setting": 2}))
    actions_file = tmp_path / "actions.json"
    actions_file.write_text(json.dumps(actions))
    init = ",".join(repr(float(x)) for x in state)
    expected = lines_of(
        run_stps(stps, "rollout", str(config), "--actions", str(actions_file), "--seed", "1", f"--init-state={init}")
    )
    assert ticks == expected


def test_unseeded_resets_follow_the_seeded_one() -> None:
    a, b = gpstps.make("crane"), gpstps.make("crane")
    a.reset(seed=11)
    b.reset(seed=11)
    for _ in range(3):
        _, info_a = a.reset()
        _, info_b = b.reset()
        assert info_a["task_seed"] == info_b["task_seed"]
    _, info = a.reset(seed=11)
    assert info["task_seed"] == 11


def test_settings_reach_the_task() -> None:
    one = gpstps.make("crane", setting=1)
    two = gpstps.make("crane", setting=2)
    assert json.loads(one.spec_json())["setting"] == 1
    assert json.loads(two.spec_json())["setting"] == 2
    assert "observation noise" in gpstps.make("observation_noise", std=0.3, inner="crane").describe()
    assert gpstps.make("drop_dims", keep=[1], inner="CartPole-v1").observation_space.shape == (1,)
