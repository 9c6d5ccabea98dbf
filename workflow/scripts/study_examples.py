"""Rule study_examples: the realistic and unrealistic examples shown before the task (7.5)."""

from pathlib import Path

from fourdface.stages.stimuli import study_examples
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, p = snakemake.input, snakemake.params
registered = {s: [c for c in i.registered if Path(c).parent.name == s] for s in p.sequences}
study_examples(
    snakemake.params.dataset,
    i.smiles,
    dict(zip(p.sequences, i.models, strict=True)),
    dict(zip(p.sequences, i.bvectors, strict=True)),
    registered,
    snakemake.output.realistic,
    snakemake.output.unrealistic,
    degree=p.exp2.degree,
    n_pcs=p.exp2.n_pcs,
    fps=p.fps,
    interactions_csv=i.get("interactions"),
)
