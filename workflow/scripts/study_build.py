"""Rule study: a data set's study as a static jsPsych experiment folder (issue #25)."""

from pathlib import Path

from fourdface.stages.study import build_study
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
build_study(
    i.design,
    snakemake.wildcards.dataset,
    snakemake.params.videos,
    {"realistic": i.realistic, "unrealistic": i.unrealistic},
    Path(snakemake.output.index).parent,
    npm_cache=snakemake.params.npm_cache,
)
