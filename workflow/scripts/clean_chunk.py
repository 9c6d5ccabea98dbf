"""Rule clean_chunk: clean a chunk of raw frames and render their Unified Texture Maps."""

from fourdface.io.manifest import chunk_frames_range, frame_files
from fourdface.preprocess import preprocess_chunk
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
seq = snakemake.params.sequence
frames = chunk_frames_range(snakemake.wildcards.chunk, snakemake.params.chunk_frames, seq.n_frames)
raw = frame_files(snakemake.params.data_root, seq)[frames.start : frames.stop]
preprocess_chunk(
    raw, frames.start, snakemake.output[0], clean=snakemake.params.clean, utm=snakemake.params.utm
)
