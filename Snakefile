# fourdface: run from the repository root, e.g.
#   snakemake --cores 2 results/exp1_classification.csv
# The workflow itself lives in workflow/ (Snakemake-catalog layout).


include: "workflow/Snakefile"


# Snakemake takes the default target from this file only, not from an included one.
rule default:
    default_target: True
    input:
        rules.all.input,
