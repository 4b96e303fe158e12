"""The example scripts of `python/examples/` run as a user runs them (each in its own process)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

EXAMPLES = ROOT / "python" / "examples"


def run_example(name: str, *args: str, cwd: Path) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], cwd=cwd, capture_output=True, text=True
    )
    assert done.returncode == 0, f"{name} failed ({done.returncode}):\n{done.stderr}"
    return done.stdout


@pytest.mark.parametrize("name", ["tasks_as_gymnasium.py", "self_triggered_agent.py"])
def test_example_runs(name: str, tmp_path: Path) -> None:
    assert run_example(name, cwd=tmp_path).strip()


def test_saved_agent_example_reads_a_learned_folder(learned: Path, tmp_path: Path) -> None:
    assert "mean_return" in run_example("saved_agent.py", str(learned), cwd=tmp_path)


def test_learn_python_env_example_learns_the_room(tmp_path: Path) -> None:
    out = run_example("learn_python_env.py", str(tmp_path / "room"), cwd=tmp_path)
    table = {line.split()[0]: line.split()[1:] for line in out.splitlines()[-4:]}
    assert set(table) == {"gpstps", "gpps-d1", "gpps-d2", "gpps-d4"}, out
    # Fewer decisions than deciding at every tick, and a better return than it.
    assert float(table["gpstps"][1]) < float(table["gpps-d1"][1]), out
    assert float(table["gpstps"][0]) > float(table["gpps-d1"][0]), out
