"""A results folder's curves, evaluations and summary in numpy (or pandas)."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Union

import numpy as np

from . import _gpstps

__all__ = ["results", "CURVE_DTYPE", "EVAL_DTYPE"]

#: The columns of `curves.csv` (NaN where an older file has no decisions or ticks).
CURVE_DTYPE = np.dtype(
    [
        ("method", object),
        ("seed", np.uint64),
        ("iteration", np.uint64),
        ("episodes", np.uint64),
        ("mean_return", np.float64),
        ("mean_decisions", np.float64),
        ("mean_ticks", np.float64),
    ]
)

#: The columns of `eval.csv` (NaN, or 0 episodes, where a hand-made file leaves a cell empty).
EVAL_DTYPE = np.dtype(
    [
        ("method", object),
        ("seed", np.uint64),
        ("mode", object),
        ("mean_return", np.float64),
        ("std_return", np.float64),
        ("episodes", np.uint64),
        ("mean_decisions", np.float64),
        ("std_decisions", np.float64),
        ("mean_ticks", np.float64),
    ]
)


def results(directory: Union[str, "os.PathLike[str]"], pandas: bool = False) -> Dict[str, Any]:
    """The results folder `directory` (what `stps run` writes), read through gpstps's results
    format: `curves` and `eval` as numpy structured arrays (`CURVE_DTYPE`, `EVAL_DTYPE`), or
    pandas DataFrames with `pandas=True` (pandas must be installed), and `summary` as the
    parsed `summary.json`. A file the folder lacks is `None`; a damaged one raises
    ValueError naming its row and column."""
    directory = os.fspath(directory)
    if not os.path.isdir(directory):
        raise FileNotFoundError(f"{directory} is not a folder")
    raw = _gpstps.read_results(directory)
    out: Dict[str, Any] = {}
    for key, dtype in (("curves", CURVE_DTYPE), ("eval", EVAL_DTYPE)):
        rows = raw[key]
        if rows is None:
            out[key] = None
            continue
        table = np.array([tuple(r) for r in rows], dtype=dtype)
        if pandas:
            import pandas as pd

            table = pd.DataFrame({name: table[name] for name in dtype.names})
        out[key] = table
    out["summary"] = None if raw["summary"] is None else json.loads(raw["summary"])
    return out
