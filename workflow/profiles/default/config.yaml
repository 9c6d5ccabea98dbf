# Local runs. Snakemake applies this profile by itself (through the top-level `profiles`
# link, since it looks next to the Snakefile it runs); every key is a command-line option
# (`key: value` = `--key value`), and the command line overrides any of them.
#
# Snakemake also applies it under `--profile workflow/profiles/slurm`, last, so that its
# keys win over the cluster profile's: keep here only what holds on every machine (no
# cores, executor or resources; every rule declares its own `threads:` and `resources:`,
# sized for the thesis preset, and `--cores N` on the command line says how many to use).
# `--workflow-profile none` switches it off.

# A failed job does not stop the jobs that do not depend on it; the failure is in its log.
keep-going: true
# A job interrupted last time (killed, power cut) is run again rather than trusted.
rerun-incomplete: true
# On failure, print the failed job's log.
show-failed-logs: true
# Print the shell command of shell rules.
printshellcmds: true
# Jobs started at most 100 per 10 s. Snakemake re-runs its whole scheduling round once
# per this timespan while jobs wait for a core (re-evaluating every ready job's params,
# resources and inputs); a job's end wakes it anyway. At its default (100/1s) the round
# ran every second and took half a core while ~50 registration jobs waited
# (benchmarks/README.md, issue #21 third stop). On SLURM this is also the submission
# rate: 10 jobs per second on average, so a large DAG does not hammer slurmctld.
max-jobs-per-timespan: 100/10s
