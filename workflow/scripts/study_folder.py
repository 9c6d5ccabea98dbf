"""Rule study_folder: a data set's study as a static jsPsych experiment folder (issue #25)."""

from pathlib import Path

from fourdface.stages.study import study_folder
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
study_folder(
    i.design,
    snakemake.params.dataset,
    snakemake.params.videos,
    {"realistic": i.realistic, "unrealistic": i.unrealistic},
    Path(snakemake.output.index).parent,
    npm_cache=snakemake.params.npm_cache,
)
