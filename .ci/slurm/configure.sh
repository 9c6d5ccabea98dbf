#!/usr/bin/env bash
# Write slurm.conf for one node on localhost with this machine's real CPUs and memory
# (as `slurmd -C` detects them), and make sure a MUNGE key exists. Needs root.
#
# No accounting daemon: job state comes from slurmctld, which keeps finished jobs for
# MinJobAge seconds, so Snakemake's SLURM executor tracks jobs with `squeue`
# (slurm_status_command in workflow/profiles/slurm/config.yaml). Two hours: the test
# checks every job's final state after a run of a quarter of an hour.
set -euo pipefail
source "$(dirname "$0")/env.sh"

if [ -e "$SLURM_CONF_FILE" ] && ! head -1 "$SLURM_CONF_FILE" | grep -qF "$SLURM_MARKER"; then
    echo "slurm: $SLURM_CONF_FILE exists and was not written by this script; not touching it" >&2
    exit 1
fi

host="$(hostname -s)"
# e.g. "NodeName=vm CPUs=2 Boards=1 SocketsPerBoard=1 CoresPerSocket=2 ThreadsPerCore=1
# RealMemory=24151"; the node is declared with exactly what slurmd will find.
node="$(slurmd -C | head -1)"
case "$node" in
    NodeName=*) ;;
    *) echo "slurm: 'slurmd -C' printed no node line: $node" >&2; exit 1 ;;
esac
node="${node/NodeName=$(echo "$node" | sed -E 's/^NodeName=([^ ]+).*/\1/')/NodeName=$host}"

mkdir -p "$SLURM_STATE"/{ctld,d,log} /etc/slurm
cat > "$SLURM_CONF_FILE" <<CONF
$SLURM_MARKER
ClusterName=fourdface
SlurmctldHost=$host(127.0.0.1)
# Daemons and jobs run as root: a throw-away test cluster on a CI machine.
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
StateSaveLocation=$SLURM_STATE/ctld
SlurmdSpoolDir=$SLURM_STATE/d
SlurmctldPidFile=$SLURM_STATE/slurmctld.pid
SlurmdPidFile=$SLURM_STATE/slurmd.pid
SlurmctldLogFile=$SLURM_STATE/log/slurmctld.log
SlurmdLogFile=$SLURM_STATE/log/slurmd.log
# No cgroups (containers): track job processes through /proc.
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
# Cores and memory are the consumable resources: jobs share the node.
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
# No accounting database; finished jobs stay visible to squeue for 10 minutes.
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MinJobAge=7200
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
Waittime=0
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=main Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

if [ ! -s /etc/munge/munge.key ]; then
    mkdir -p /etc/munge
    dd if=/dev/urandom bs=1 count=1024 of=/etc/munge/munge.key status=none
    chmod 400 /etc/munge/munge.key
fi
echo "slurm: wrote $SLURM_CONF_FILE ($node)"
