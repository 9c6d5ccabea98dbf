"""Rule experiment1: nu-SVM leave-one-subject-out classification of smiles (7.3)."""

from fourdface.stages.experiments import experiment1
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i = snakemake.input
datasets = [d for d in ("psych", "convo") if f"{d}_smiles" in i.keys()]
experiment1(
    {d: i[f"{d}_smiles"] for d in datasets},
    i.get("interactions"),
    {d: list(i[f"{d}_bvectors"]) for d in datasets},
    snakemake.params.exp1,
    snakemake.output.classification,
    snakemake.output.confusion,
    n_jobs=snakemake.threads,
)
