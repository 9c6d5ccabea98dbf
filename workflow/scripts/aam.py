"""Rule aam: a 3D AAM of smile frames and the b-vectors of the smiles it concerns."""

from fourdface.stages.model import SmileModel, aam
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
i, o, p = snakemake.input, snakemake.output, snakemake.params
aam(
    i.registered,
    i.smiles,
    i.mask,
    SmileModel.from_name(p.dataset, p.model, p.scope),
    o.model,
    o.bvectors,
    settings=p.aam,
    seed=p.seed,
)
