"""Saved agents in Python against `stps eval`, and results folders as numpy arrays."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import gpstps
from conftest import run_stps


def stps_eval(stps: Path, policy: Path, *args: str) -> dict:
    return json.loads(run_stps(stps, "eval", str(policy), "--json", *args))


def python_fields(report: dict) -> dict:
    return {k: report[k] for k in ["method", "agent_seed", "seed", "mode", "env", "episodes", "mean_return", "std_return", "mean_decisions", "std_decisions", "mean_ticks"]}


@pytest.mark.parametrize("policy_name", ["gpstps-seed0.json", "gpstps-seed1.json"])
def test_evaluate_equals_stps_eval(learned: Path, stps: Path, policy_name: str) -> None:
    policy = learned / "policies" / policy_name
    agent = gpstps.load(policy)
    cases = [
        ({}, []),
        ({"mode": "stochastic"}, ["--mode", "stochastic"]),
        ({"episodes": 17, "seed": 5}, ["--episodes", "17", "--seed", "5"]),
        ({"env": gpstps.make("crane", setting=2)}, ["--env", str(learned / "env2.toml")]),
        ({"env": "crane"}, ["--env", "crane"]),
    ]
    (learned / "env2.toml").write_text('[env]\ntype = "crane"\nsetting = 2\n')
    for kwargs, args in cases:
        expected = stps_eval(stps, policy, *args)
        got = python_fields(agent.evaluate(**kwargs))
        assert got == {k: expected[k] for k in got}, (kwargs, got, expected)


def test_default_evaluation_is_the_runs_eval_row(learned: Path) -> None:
    table = gpstps.results(learned)["eval"]
    for seed in [0, 1]:
        agent = gpstps.load(learned / "policies" / f"gpstps-seed{seed}.json")
        for mode in ["greedy", "stochastic"]:
            row = table[(table["seed"] == seed) & (table["mode"] == mode)]
            assert len(row) == 1
            report = agent.evaluate(mode=mode)
            assert report["mean_return"] == row["mean_return"][0]
            assert report["mean_decisions"] == row["mean_decisions"][0]
            assert report["mean_ticks"] == row["mean_ticks"][0]


def test_greedy_act_is_the_learned_policy(learned: Path) -> None:
    # policy.csv holds the run's final policies on a grid of states: the greedy action is
    # action 1 where p_action1 > 0.5, the greedy duration the mean at that action, rounded
    # half away from zero and clipped to 1..=tau_max.
    agent = gpstps.load(learned / "policies" / "gpstps-seed0.json")
    with open(learned / "policy.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["method"] == "gpstps" and r["seed"] == "0"]
    assert len(rows) > 10
    for row in rows:
        p, mean = float(row["p_action1"]), float(row["duration_mean"])
        expected = (int(p > 0.5), int(np.clip(np.floor(mean + 0.5), 1, agent.tau_max)))
        assert agent.act([float(row["state"])]) == expected, row


def test_acting_in_a_control_loop(learned: Path) -> None:
    agent = gpstps.load(learned / "policies" / "gpstps-seed0.json")
    env = gpstps.SelfTriggered(gpstps.make("crane", setting=1), tau_max=agent.tau_max)
    obs, _ = env.reset(seed=4)
    done, decisions = False, 0
    while not done:
        action, duration = agent.act(obs)
        assert action in (0, 1) and 1 <= duration <= agent.tau_max
        obs, _, terminated, truncated, info = env.step((action, duration))
        decisions += 1
        assert info["decisions"] == decisions
        done = terminated or truncated
    # Stochastic acting draws from the agent's own stream, which seed() restarts.
    states = np.linspace(0, 6, 20)
    agent.seed(3)
    first = [agent.act([s], mode="stochastic") for s in states]
    agent.seed(3)
    assert first == [agent.act([s], mode="stochastic") for s in states]
    assert len(set(first)) > 1
    with pytest.raises(ValueError, match="mode"):
        agent.act([1.0], mode="best")
    with pytest.raises(gpstps.GpstpsError):
        agent.act([1.0, 2.0])


def test_results_are_the_csv_files(learned: Path) -> None:
    res = gpstps.results(learned)
    assert res["curves"].dtype == gpstps.CURVE_DTYPE and res["eval"].dtype == gpstps.EVAL_DTYPE
    for key, file in [("curves", "curves.csv"), ("eval", "eval.csv")]:
        with open(learned / file, newline="") as f:
            rows = list(csv.DictReader(f))
        table = res[key]
        assert len(rows) == len(table) > 0
        for row, got in zip(rows, table):
            for column in table.dtype.names:
                value = got[column]
                if isinstance(value, str):
                    assert value == row[column]
                elif isinstance(value, np.floating):
                    assert value == float(row[column]), (column, row)
                else:
                    assert value == int(row[column]), (column, row)
    # Three iterations: the initial policies' batch (iteration 0) and two updates.
    assert sorted(set(res["curves"]["iteration"].tolist())) == [0, 1, 2]
    with open(learned / "summary.json") as f:
        assert res["summary"] == json.load(f)


def test_results_as_dataframes_are_the_arrays(learned: Path) -> None:
    import pandas as pd  # installed by scripts/python/test.sh

    arrays = gpstps.results(learned)
    frames = gpstps.results(learned, pandas=True)
    for key in ("curves", "eval"):
        frame, table = frames[key], arrays[key]
        assert isinstance(frame, pd.DataFrame)
        assert list(frame.columns) == list(table.dtype.names)
        assert len(frame) == len(table)
        for column in table.dtype.names:
            assert frame[column].tolist() == table[column].tolist(), column
    assert frames["summary"] == arrays["summary"]


def test_python_m_gpstps_runs_stps(learned: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "gpstps", "envs"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "crane" in done.stdout and "observation_noise" in done.stdout
    done = subprocess.run(
        [sys.executable, "-m", "gpstps", "eval", str(learned / "policies" / "gpstps-seed0.json"), "--json"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    row = gpstps.results(learned)["eval"]
    greedy = row[(row["seed"] == 0) & (row["mode"] == "greedy")]["mean_return"][0]
    assert json.loads(done.stdout)["mean_return"] == greedy
    done = subprocess.run([sys.executable, "-m", "gpstps", "eval", "/nonexistent.json"], capture_output=True, text=True)
    assert done.returncode == 1 and "error" in done.stderr
