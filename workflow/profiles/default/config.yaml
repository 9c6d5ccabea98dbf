# Local runs. Snakemake applies this profile by itself (through the top-level `profiles`
# link, since it looks next to the Snakefile it runs); every key is a command-line option.

# A failed job does not stop the jobs that do not depend on it; the failure is in its log.
keep-going: true
# A job interrupted last time (killed, power cut) is run again rather than trusted.
rerun-incomplete: true
# On failure, print the failed job's log.
show-failed-logs: true
# Print the shell command of shell rules.
printshellcmds: true
# Resources of a rule that declares none (every rule of this workflow declares its own).
default-resources:
  - mem_mb=2000
  - runtime=30
