"""Rule clean_chunk: clean a chunk of raw frames and render their Unified Texture Maps."""

from fourdface.stages.clean import clean_chunk
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
p = snakemake.params
clean_chunk(
    p.data_root,
    p.sequence,
    p.chunk,
    p.chunk_frames,
    snakemake.output[0],
    clean=p.clean,
    utm=p.utm,
    mm_per_unit=p.mm_per_unit,
)
