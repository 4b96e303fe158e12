#!/usr/bin/env bash
# Creates (once) the virtual environment of the peer benchmarks: GPflow 2.11 on
# tensorflow-cpu 2.19 (numpy < 2), and Gymnasium 1.4. GPflow, tf-keras and
# tensorflow-probability are installed with --no-deps because their declared
# requirements pull a full `tensorflow` next to tensorflow-cpu; their real run-time
# dependencies are listed here instead.
# Usage: scripts/peers/setup_venv.sh [VENV_DIR]   (default: target/peers-venv)
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV="${1:-target/peers-venv}"
PY="${PYTHON:-python3}"
if [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c "import gpflow, gymnasium" 2>/dev/null; then
    echo "$VENV is ready"
    exit 0
fi
"$PY" -m venv "$VENV"
PIP="$VENV/bin/pip"
"$PIP" install --upgrade pip
"$PIP" install "tensorflow-cpu==2.19.*" "numpy<2" scipy threadpoolctl \
    "gymnasium==1.4.*" \
    check_shapes deprecated lark multipledispatch packaging setuptools tabulate typing_extensions \
    absl-py cloudpickle decorator dm-tree gast six
"$PIP" install --no-deps "gpflow==2.11.*" "tf-keras==2.19.*" "tensorflow-probability==0.25.*"
"$VENV/bin/python" -c "import gpflow, gymnasium, tensorflow as tf; print('gpflow', gpflow.__version__, 'tf', tf.__version__, 'gymnasium', gymnasium.__version__)"
