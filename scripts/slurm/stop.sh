#!/usr/bin/env bash
# Stop the daemons scripts/slurm/start.sh started (listed in $STATE_DIR/started),
# after cancelling any jobs so no job processes outlive slurmd. Idempotent.
set -euo pipefail

STATE_DIR=${GPSTPS_SLURM_STATE:-/run/gpstps-slurm}
MARKER=$STATE_DIR/started

log() { echo "slurm/stop.sh: $*"; }

is_daemon() {
    [ -n "$2" ] && [ "$(cat "/proc/$2/comm" 2>/dev/null)" = "$1" ] &&
        [ "$(awk '{ print $3 }' "/proc/$2/stat" 2>/dev/null)" != Z ]
}

if [ ! -f "$MARKER" ]; then
    log "nothing to stop (no $MARKER)"
    exit 0
fi
[ "$(id -u)" -eq 0 ] || { echo "slurm/stop.sh: error: must run as root" >&2; exit 1; }

pid_of() { awk -v n="$1" '$1 == n { print $2 }' "$MARKER"; }

# Cancel jobs while slurmctld and slurmd can still kill their processes.
ctld=$(pid_of slurmctld)
if is_daemon slurmctld "$ctld" && ids=$(squeue -h -o %A 2>/dev/null) && [ -n "$ids" ]; then
    log "cancelling jobs: $(echo "$ids" | tr '\n' ' ')"
    # shellcheck disable=SC2086 # word splitting of job ids is intended
    scancel $ids 2>/dev/null || true
    for _ in $(seq 1 30); do
        [ -z "$(squeue -h -o %A 2>/dev/null)" ] && break
        sleep 1
    done
fi

# Stop in reverse start order: slurmd, slurmctld, munged.
failed=0
for name in slurmd slurmctld munged; do
    pid=$(pid_of "$name")
    is_daemon "$name" "$pid" || continue
    log "stopping $name (pid $pid)"
    kill -TERM "$pid" 2>/dev/null || true
    for _ in $(seq 1 150); do
        is_daemon "$name" "$pid" || break
        sleep 0.2
    done
    if is_daemon "$name" "$pid"; then
        log "$name (pid $pid) ignored SIGTERM for 30s; sending SIGKILL"
        kill -KILL "$pid" 2>/dev/null || true
        sleep 1
        if is_daemon "$name" "$pid"; then
            echo "slurm/stop.sh: error: $name (pid $pid) will not exit" >&2
            failed=1
        fi
    fi
done
[ "$failed" -eq 0 ] || exit 1

rm -f "$MARKER" "$STATE_DIR/slurmctld.pid" "$STATE_DIR/slurmd.pid"
log "stopped (logs kept in $STATE_DIR/log)"
