"""Rule fig6_5_polynomial_fit: PC 1 of a smile's b-vectors with its polynomial, B-spline
and piecewise fits (thesis Figs. 6.5, 6.7), and the fit errors."""

import matplotlib.pyplot as plt

from fourdface.model.bvectors import read_bvectors
from fourdface.model.curves import compare_fits
from fourdface.workflow import log_to_rule_log

log = log_to_rule_log(snakemake)
(key, (frames, B)), *_ = read_bvectors(snakemake.input.bvectors).items()
p = snakemake.params
curves, errors = compare_fits(B[:, : p.n_pcs], p.degree, p.control_points)
curves.insert(0, "sequence", key[1])
curves.to_csv(snakemake.output.csv, index=False)
errors.to_csv(snakemake.output.errors, index=False)
pc1 = curves[curves["pc"] == 1]
fig, ax = plt.subplots(figsize=(7, 4))
ax.plot(pc1["frame"], pc1["bvector"], "k.", ms=4, label="b-vector (PC 1)")
ax.plot(pc1["frame"], pc1["polynomial"], label=f"polynomial, degree {p.degree}")
n_cp = int(errors.loc[errors["fit"] == "bspline", "parameters"].iloc[0])
ax.plot(pc1["frame"], pc1["bspline"], "--", label=f"cubic B-spline, {n_cp} control points")
ax.plot(pc1["frame"], pc1["piecewise"], ":", label="onset/apex/offset quadratics")
ax.set(xlabel="frame", ylabel="b-vector value", title=f"{key[0]}/{key[1]}")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(snakemake.output.png, dpi=150)
log.info("fit errors:\n%s", errors.to_string(index=False))
