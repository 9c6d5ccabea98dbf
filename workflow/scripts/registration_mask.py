"""Rule registration_mask: cut, flatten and annotate the registration mask (thesis 5.6.1)."""

from fourdface.register.mask import make_registration_mask
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
cfg = snakemake.params.register
mask = make_registration_mask(
    snakemake.input.qc,
    snakemake.input.annotation,
    snakemake.output.mask,
    snakemake.output.landmarks,
    mask=snakemake.input.get("hand_made", "auto"),
    margin_iod=cfg["mask_margin_iod"],
    texture_size=cfg["texture_size"],
    truth=snakemake.input.get("truth"),
)
log.info("registration mask: %d vertices, %d faces", len(mask.vertices), len(mask.faces))
