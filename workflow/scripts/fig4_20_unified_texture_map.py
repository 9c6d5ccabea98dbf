"""Rule figure_script, Fig. 4.20: one frame before and after pre-processing."""

from pathlib import Path

from fourdface.io.manifest import frame_files, frame_name
from fourdface.stages.figures_ch4 import fig4_20_unified_texture_map
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
p = snakemake.params.named
raw = frame_files(p["data_root"], p["sequence"])[0]
cleaned = Path(snakemake.input.chunk) / f"{frame_name(0)}.obj"
table = fig4_20_unified_texture_map(
    raw,
    cleaned,
    snakemake.output.png,
    snakemake.output.csv,
    mm_per_unit=p["mm_per_unit"],
)
log.info("raw and cleaned topology:\n%s", table.to_string(index=False))
