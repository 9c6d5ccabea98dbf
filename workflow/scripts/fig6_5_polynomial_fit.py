"""Rule fig6_5_polynomial_fit: PC 1 of a smile's b-vectors with its polynomial, B-spline
and piecewise fits (thesis Figs. 6.5, 6.7), and the fit errors."""

from fourdface.stages.figures_ch6 import fig6_5_polynomial_fit
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
p = snakemake.params
errors = fig6_5_polynomial_fit(
    snakemake.input.bvectors,
    snakemake.output.png,
    snakemake.output.csv,
    snakemake.output.errors,
    degree=p.degree,
    n_pcs=p.n_pcs,
    control_points=p.control_points,
)
log.info("fit errors:\n%s", errors.to_string(index=False))
