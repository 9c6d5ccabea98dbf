# Shared settings of the local single-node Slurm (sourced by the other scripts).
# FOURDFACE_SLURM_STATE: PID files, daemon logs, spool and controller state.
SLURM_STATE="${FOURDFACE_SLURM_STATE:-/var/tmp/fourdface-slurm}"
# The configuration every Slurm client reads by default (sbatch, squeue, srun in jobs).
SLURM_CONF_FILE=/etc/slurm/slurm.conf
# First line of a slurm.conf written by configure.sh: only such a file is overwritten.
SLURM_MARKER="# fourdface local single-node Slurm (.ci/slurm/configure.sh)"
