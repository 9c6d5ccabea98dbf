"""Rule aam: a 3D AAM of smile frames and the b-vectors of the smiles it concerns."""

from fourdface.config import AamSettings
from fourdface.stages.model import SmileModel, smile_aam
from fourdface.workflow import log_to_rule_log

log_to_rule_log(snakemake)
wc, i, o = snakemake.wildcards, snakemake.input, snakemake.output
smile_aam(
    i.registered,
    i.smiles,
    i.mask,
    SmileModel.from_name(wc.dataset, wc.model, wc.scope),
    o.model,
    o.bvectors,
    aam=AamSettings.from_mapping(snakemake.params.aam),
    seed=snakemake.params.seed,
)
