# SLURM cluster runs through Snakemake's own executor plugin
# (pip install -e ".[cluster]": snakemake-executor-plugin-slurm). Run it from the
# repository root on a login node, in the environment jobs should use:
#
#   snakemake --profile workflow/profiles/slurm all --config data_root=/path/to/captures
#
# (on your own captures; `--config preset=thesis` without a data root would first generate
# the synthetic thesis-size data set: ~3.3 TB and ~78 core-hours, docs/cluster.md).
# Set slurm_account below first: the workflow refuses its placeholder at planning.
#
# Every key is a Snakemake command-line option (`key: value` = `--key value`); the
# command line overrides any of them. Snakemake runs on the login node, submits each job
# (or group of jobs) with sbatch, and tracks it until it completes; inside a job a
# second Snakemake runs the rule. Site-specific values are marked SITE.
# Snakemake applies workflow/profiles/default on top (its keys win; it sets only
# keep-going, rerun-incomplete, show-failed-logs, printshellcmds, as here).

# Submit jobs to SLURM with sbatch instead of running them here.
executor: slurm
# Most CPUs one job asks for (threads above it are capped; no rule declares more than
# 2), and the width of a group job: its packed jobs run this many at a time, in layers
# whose runtimes add up. Not a limit on the cluster's total (that is `jobs`). SITE: no
# more than a node's CPUs, or a group job waits in the queue for ever (PartitionConfig).
cores: 4
# Jobs in the queue at once (pending + running). ~5,800 jobs plan at the thesis preset;
# a few hundred keeps the queue full without flooding the scheduler.
jobs: 200
# Jobs submitted at most: 100 per 10 s, set in workflow/profiles/default (whose keys win
# over this file's), so a large DAG does not hammer slurmctld.
# Status queries per second at most (one query covers every active job).
max-status-checks-per-second: 1
# Seconds to wait for a job's outputs to appear on this node after the job ended: shared
# file systems (NFS, Lustre, GPFS) show other nodes' writes with a delay.
latency-wait: 60
# A failed job does not stop the jobs that do not depend on it; its log says why.
keep-going: true
# A job that was running when the last run died (killed, node failure, cancelled) is
# run again rather than its partial outputs trusted.
rerun-incomplete: true
# A failed job is submitted again once (node failure, preemption); resource callables
# could scale with `attempt`, the declared values here do not.
retries: 1
# On failure, print the failed job's log.
show-failed-logs: true
# Print the shell command of shell rules.
printshellcmds: true

# Resources of every job unless its rule or set-resources says otherwise.
default-resources:
  # SITE: the SLURM account charged (sbatch -A; `sacctmgr show associations user=$USER
  # format=account` lists yours). Snakemake checks it with sacctmgr. The placeholder stops
  # the workflow at planning (workflow/Snakefile). On the command line, --default-resources
  # replaces this whole block: give every key of it there, or edit it here.
  slurm_account: "SET-YOUR-ACCOUNT"
  # SITE: the partition jobs go to (sbatch -p); `sinfo -s` lists them.
  slurm_partition: "main"
  # Memory per job, MB (sbatch --mem), for rules that declare none.
  mem_mb: 2000
  # Wall-clock limit per job, minutes (sbatch -t), for rules that declare none.
  runtime: 30
  # Scratch disk per job, MB. The plugin requests none from SLURM; a constant spares
  # Snakemake its default (twice the input size), whose evaluation is a third of the
  # thesis-size DAG's planning time.
  disk_mb: 1000

# Per-rule resources for the cluster, from `python benchmarks/scale.py --preset thesis`
# (benchmarks/README.md: per thesis-size frame, one core, 2026-12-14 on a loaded 2-core
# VM) with head-room: synthesis 1.8 CPU s and 392 MB peak, cleaning + UTM 1.7 CPU s and
# 370 MB peak. A rule not listed keeps the `resources:` of its rule file. `cpus_per_task` is
# sbatch's --cpus-per-task (by default the rule's `threads`). SITE: raise `runtime` on
# slower nodes (a job past it is killed, then retried once, see `retries`).
set-resources:
  # Synthetic psych sequence: up to 500 frames (~15 min at 1.8 s/frame).
  synth_psych_sequence:
    mem_mb: 1000
    runtime: 60
    cpus_per_task: 1
  # Synthetic one-minute conversation side: 3,600 frames (~1.8 h).
  synth_convo_side:
    mem_mb: 1000
    runtime: 360
    cpus_per_task: 1
  # Cleaning + Unified Texture Map of one chunk (config chunk_frames = 60 frames, ~2 min).
  clean_chunk:
    mem_mb: 1000
    runtime: 20
    cpus_per_task: 1
  # Multi-threaded model and experiment jobs get their threads as CPUs.
  aam:
    cpus_per_task: 2
  experiment1:
    cpus_per_task: 2

# Jobs of seconds are bundled so no cluster job is shorter than a few minutes: each rule
# named here joins a group, and `group-components` packs that many of the group's
# independent jobs into one sbatch submission.
groups:
  - clean_qc=sequence_qc
  - synth_manifest=synth_small
  - synth_conversation=synth_small
group-components:
  # Per-sequence QC tables (141 at the thesis preset): a few seconds each; 40 per job
  # run 4 at a time (`cores`), a 4-CPU job of a few minutes.
  - sequence_qc=40
  # The manifest and the 17 conversations' ELAN files: under a second each.
  - synth_small=20

# Options of the SLURM executor plugin (snakemake-executor-plugin-slurm).
# Query job states with squeue, not sacct: sacct needs slurmdbd (accounting), and
# without it the status query never sees jobs finish. squeue sees a finished job for
# slurmctld's MinJobAge seconds (default 300), longer than the status interval.
# SITE: where slurmdbd runs, `sacct` is equally fine.
slurm-status-command: squeue
# Seconds before the first status query after a submission (and between queries while
# jobs finish; the plugin adds 10 s per query that finds nothing finished, up to 180 s).
slurm-init-seconds-before-status-checks: 20
# SLURM's own job logs (stdout/stderr of sbatch) go here; deleted when a job succeeds,
# kept when it fails. The rule logs are under logs/<preset>/ as in local runs.
slurm-logdir: logs/slurm
