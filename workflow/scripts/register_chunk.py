"""Rule register_chunk: register a chunk of cleaned frames to the mask (thesis 5.6)."""

from fourdface.stages.register import register_chunk
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, p = snakemake.input, snakemake.params
register_chunk(
    i.mask,
    i.mask_landmarks,
    i.qc,
    i.tracks,
    p.sequence,
    p.chunk,
    p.chunk_frames,
    snakemake.output[0],
    register=p.register,
    dense=p.dense,
    smiles=i.get("smiles") or None,
    subject_annotations=i.get("subject_annotations") or None,
)
