# Thesis figures of chapter 6 drawn from the workflow's outputs (issue #24); each
# results/figures/figC_N_<slug>.png has its data as CSV beside it and a report caption.

FIGURES_CH6 = []
