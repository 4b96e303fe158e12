#!/usr/bin/env bash
# The Python package's tests from a clean clone: a virtual environment (.venv, or $GPSTPS_VENV),
# maturin, Gymnasium, pytest and pandas (for `gpstps.results(..., pandas=True)`) from PyPI, `pip
# install ./python` (the one install command README gives; maturin builds the extension in
# release mode into the workspace's target folder), then pytest on python/tests. The tests
# compare with the `stps` binary: target/debug/stps when `cargo test` built it, else one built
# here (release, without the NN baseline, which reuses the extension's build). Pytest's summary
# line is the last thing printed.
set -euo pipefail
cd "$(dirname "$0")/../.."
export CARGO_INCREMENTAL=0
venv="${GPSTPS_VENV:-$PWD/.venv}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet 'maturin>=1.8,<2' 'gymnasium>=1.0,<2' 'numpy>=1.21' 'pytest>=7' 'pandas>=1.3'
# Rebuilt and reinstalled each time, so that the tests see this tree's code.
"$venv/bin/python" -m pip install --quiet --no-deps --force-reinstall ./python

if [ -z "${GPSTPS_STPS:-}" ]; then
    if [ -x target/debug/stps ]; then
        export GPSTPS_STPS="$PWD/target/debug/stps"
    else
        cargo build --release --quiet -p gpstps --no-default-features --bin stps
        export GPSTPS_STPS="$PWD/target/release/stps"
    fi
fi
echo "comparing with $GPSTPS_STPS"

# pytest exits 5 when it collects no test: that is a failure here too.
cd python/tests
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
