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
