# fourdface: run from the repository root, e.g.
#   snakemake --cores 2 results/exp1_classification.csv   # the main job: experiment 1
#   snakemake --cores 2                                   # the default target: rule `all`
#   snakemake --cores 2 figures                           # every thesis figure
# The workflow itself lives in workflow/ (Snakemake-catalog layout).


include: "workflow/Snakefile"


# Snakemake takes the default target from this file only, not from an included one: `all`
# (workflow/Snakefile says what it builds).
rule default:
    default_target: True
    input:
        rules.all.input,
