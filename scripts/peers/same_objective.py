#!/usr/bin/env python3
"""SciPy's L-BFGS-B and gpstps's L-BFGS on the very same objective, from the same start.

For each fit data set of `peers.py` (written to `target/peers/data/` by `scripts/peers/run.sh`
or by this script), `cargo bench --bench peers -- --serve FILE` serves the objective that
`fit_sparse_gp` minimises (N J = -F plus the penalty, over the free packed parameters: the
log-parameters and the pseudo-inputs) and SciPy's `minimize(method="L-BFGS-B")` minimises it
with its default stopping rule (ftol = 1e7 eps, gtol = 1e-5) and `maxiter` = 100; then
`cargo bench --bench peers -- --fit FILE` runs gpstps's own fit (default options) on the same
file. Both sides see one parametrisation, so the evaluations and final bounds compare the
optimisers alone (GPflow's `Scipy().minimize` in `peers.py` works on softplus-transformed
parameters instead); the last two columns run SciPy on the same objective with the positive
parameters reparametrised by softplus, as GPflow does, to separate the parametrisation from the
optimiser. Only numpy and scipy are needed:

    python3 -m venv target/scipy-venv && target/scipy-venv/bin/pip install "numpy<2" scipy
    target/scipy-venv/bin/python scripts/peers/same_objective.py
"""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
import peers  # noqa: E402  (the data sets and their sizes)


def scipy_fit(path, d, softplus=False):
    """SciPy's L-BFGS-B on the served objective. With `softplus`, the positive parameters (the
    first D + 2 free entries: the kernel variance, D lengthscales and the noise, served as
    logarithms) are optimised as GPflow does, through p = softplus(phi); the pseudo-inputs as
    served."""
    import numpy as np
    from scipy.optimize import minimize

    cmd = ["cargo", "bench", "--quiet", "--no-default-features", "--bench", "peers", "--", "--serve", str(path)]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    start = np.asarray(json.loads(proc.stdout.readline())["start"])

    def served(theta):
        proc.stdin.write(json.dumps([float(v) for v in theta]) + "\n")
        proc.stdin.flush()
        r = json.loads(proc.stdout.readline())
        return r["cost"], np.asarray(r["grad"])

    k = d + 2
    if softplus:
        x0 = np.concatenate([np.log(np.expm1(np.exp(start[:k]))), start[k:]])

        def fun(x):
            phi = x[:k]
            p = np.logaddexp(0.0, phi)
            cost, grad = served(np.concatenate([np.log(p), x[k:]]))
            grad = grad.copy()
            grad[:k] *= 1.0 / (1.0 + np.exp(-phi)) / p  # d log p / d phi
            return cost, grad
    else:
        x0, fun = start, served

    res = minimize(fun, x0, jac=True, method="L-BFGS-B", options={"maxiter": 100})
    proc.stdin.close()
    best = json.loads(proc.stdout.readline())
    proc.wait()
    return {"iterations": int(res.nit), "evaluations": int(res.nfev), "bound": -float(res.fun),
            "best_bound": best["bound"], "message": str(res.message)}


def ours(path):
    cmd = ["cargo", "bench", "--quiet", "--no-default-features", "--bench", "peers", "--", "--reps", "1", "--fit", str(path)]
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return json.loads([line for line in out.splitlines() if line.startswith("{")][-1])


def main():
    peers.write_data()
    subprocess.run(["cargo", "bench", "--quiet", "--no-default-features", "--bench", "peers", "--no-run"], cwd=ROOT, check=True)
    lines = [
        "| N | M | D | gpstps iterations / evaluations | gpstps stop | gpstps bound | SciPy L-BFGS-B iterations / evaluations | SciPy bound | bound difference (gpstps - SciPy) | SciPy, softplus: iterations / evaluations | SciPy, softplus: bound |",
        "|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    for n, m, d in peers.FIT_SIZES:
        path = peers.data_file("fit", n, m, d)
        o = ours(path)
        s = scipy_fit(path, d)
        sp = scipy_fit(path, d, softplus=True)
        lines.append(
            f"| {n:,} | {m} | {d} | {o['iterations']} / {o['evaluations']} | {o.get('stop', '-')} | "
            f"{o['bound']:.6f} | {s['iterations']} / {s['evaluations']} | {s['bound']:.6f} | "
            f"{o['bound'] - s['bound']:+.2e} | {sp['iterations']} / {sp['evaluations']} | "
            f"{sp['bound']:.6f} |"
        )
        print(lines[-1], file=sys.stderr)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
