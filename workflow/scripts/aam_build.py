"""Rules aam_without_subject, aam_all_sequences, aam_per_sequence: a 3D AAM of smile frames
and the b-vectors of the data set's (or the sequence's) smile frames."""

from fourdface.experiments.smiles import read_smile_table
from fourdface.model.bvectors import write_bvectors
from fourdface.stages.model import build_smile_aam
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
smiles = read_smile_table(snakemake.input.smiles)
smiles = smiles[smiles["dataset"] == snakemake.wildcards.dataset]
held_out = snakemake.wildcards.get("subject")
sequence = snakemake.wildcards.get("sequence")
if sequence is not None:  # per sequence: its own smiles train it and get b-vectors
    smiles = smiles[smiles["sequence"] == sequence]
model, table, n_train = build_smile_aam(
    snakemake.input.registered,
    smiles,
    snakemake.input.mask,
    train=lambda s: s["subject"] != held_out,
    energy=snakemake.params.aam["energy"],
    seed=snakemake.params.seed,
)
model.save(snakemake.output.model)
write_bvectors(snakemake.output.bvectors, table)
log.info("AAM of %d frames: %d b-vector values", n_train, model.n_params)
