"""Rule fig4_20_unified_texture_map: one frame before and after pre-processing."""

from pathlib import Path

from fourdface.io.manifest import frame_files, frame_name
from fourdface.stages.figures_ch4 import fig4_20_unified_texture_map
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
raw = frame_files(snakemake.params.data_root, snakemake.params.sequence)[0]
cleaned = Path(snakemake.input.chunk) / f"{frame_name(0)}.obj"
table = fig4_20_unified_texture_map(
    raw,
    cleaned,
    snakemake.output.png,
    snakemake.output.csv,
    mm_per_unit=snakemake.params.mm_per_unit,
)
log.info("raw and cleaned topology:\n%s", table.to_string(index=False))
