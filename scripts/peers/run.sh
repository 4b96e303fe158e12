#!/usr/bin/env bash
# Side-by-side timings of gpstps against GPflow and Gymnasium (see peers.py).
# Usage: scripts/peers/run.sh [--rounds R] [--reps K] [--write]
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV="${PEERS_VENV:-target/peers-venv}"
scripts/peers/setup_venv.sh "$VENV"
exec "$VENV/bin/python" scripts/peers/peers.py "$@"
