#!/usr/bin/env bash
# Start munged, slurmctld and slurmd (PID files under $FOURDFACE_SLURM_STATE) and wait
# until `sinfo` shows the node idle. Needs root and a configure.sh run before.
set -euo pipefail
source "$(dirname "$0")/env.sh"
mkdir -p "$SLURM_STATE"/{ctld,d,log} /run/munge

running() { [ -s "$1" ] && kill -0 "$(cat "$1")" 2>/dev/null; }

if ! running "$SLURM_STATE/munged.pid"; then
    # As root: munged refuses a root-owned key otherwise; --force also clears a stale socket.
    munged --force --pid-file="$SLURM_STATE/munged.pid" \
        --log-file="$SLURM_STATE/log/munged.log"
fi
for _ in $(seq 50); do munge -n >/dev/null 2>&1 && break; sleep 0.1; done
munge -n | unmunge >/dev/null

# -c: a fresh controller, without the jobs of an earlier run left in its saved state.
running "$SLURM_STATE/slurmctld.pid" || slurmctld -c
running "$SLURM_STATE/slurmd.pid" || slurmd

host="$(hostname -s)"
for _ in $(seq 300); do
    state="$(sinfo -h -n "$host" -o %T 2>/dev/null || true)"
    if [ "$state" = idle ] || [ "$state" = mixed ] || [ "$state" = allocated ]; then
        echo "slurm: node $host $state after $SECONDS s"
        sinfo
        exit 0
    fi
    sleep 0.1
done
echo "slurm: node $host not idle after 30 s (state '${state:-none}'); logs in $SLURM_STATE/log" >&2
tail -20 "$SLURM_STATE"/log/*.log >&2 || true
exit 1
