"""Rule registration_eval: registration errors against the synthetic ground truth."""

from pathlib import Path

from fourdface.io.manifest import frame_files
from fourdface.register.evaluate import evaluate_dataset
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
root, inputs = Path(snakemake.params.data_root), snakemake.input
registered = [Path(p) for p in inputs.registered]
sequences = [
    (
        s.sequence,
        [p for p in registered if p.parent.name == s.sequence],
        Path(qc),
        frame_files(root, s),
        Path(truth),
    )
    for s, qc, truth in zip(snakemake.params.sequences, inputs.clean_qc, inputs.truth, strict=True)
]
ref = snakemake.params.reference
reference = (
    Path(inputs.reference_qc),
    ref.annotated_frame,
    frame_files(root, ref),
    Path(inputs.reference_truth),
)
frames, summary = evaluate_dataset(sequences, inputs.mask, reference)
frames.to_csv(snakemake.output.frames, index=False)
summary.to_csv(snakemake.output.summary, index=False)
log.info("registration errors:\n%s", summary.to_string(index=False))
