"""Rule initialise_landmarks: place a sequence's 28 landmarks automatically (issue #10)."""

from pathlib import Path

from fourdface.landmarks.sequence import initialise_sequence
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
reference = snakemake.input.get("reference_qc")
initialise_sequence(
    Path(snakemake.input.qc).parent,
    snakemake.params.frame,
    snakemake.output.landmarks,
    snakemake.output.record,
    reference_clean_dir=Path(reference).parent if reference else None,
    reference_annotation=snakemake.input.get("reference_annotation"),
)
