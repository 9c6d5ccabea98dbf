"""Rule register_chunk: register a chunk of cleaned frames to the mask (thesis 5.6)."""

from fourdface.io.manifest import chunk_frames_range
from fourdface.register import read_mask, register_chunk
from fourdface.register.dense import DenseParams
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
sequence = snakemake.params.sequence
frames = chunk_frames_range(
    snakemake.wildcards.chunk, snakemake.params.chunk_frames, sequence.n_frames
)
qc = register_chunk(
    read_mask(snakemake.input.mask, snakemake.input.mask_landmarks),
    snakemake.input.qc,
    snakemake.input.tracks,
    frames,
    snakemake.output[0],
    texture_size=snakemake.params.register["texture_size"],
    method=snakemake.params.register["method"],
    annotated_frame=sequence.annotated_frame,
    dense=DenseParams.from_config(snakemake.params.dense),
)
log.info("registered %d of %d frames", int(qc["ok"].sum()), len(qc))
