#!/usr/bin/env bash
# Stop slurmd, slurmctld and munged, each by its PID file, and wait until they are gone.
set -uo pipefail
source "$(dirname "$0")/env.sh"
for daemon in slurmd slurmctld munged; do
    pidfile="$SLURM_STATE/$daemon.pid"
    [ -s "$pidfile" ] || continue
    pid="$(cat "$pidfile")"
    if kill -0 "$pid" 2>/dev/null; then
        kill "$pid"
        for _ in $(seq 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
        if kill -0 "$pid" 2>/dev/null; then
            echo "slurm: $daemon ($pid) did not stop; killing it" >&2
            kill -9 "$pid"
        fi
        echo "slurm: stopped $daemon ($pid)"
    fi
    rm -f "$pidfile"
done
