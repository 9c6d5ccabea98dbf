# The experiments of thesis chapter 7 as targets; tables are tidy CSV under results/.


rule experiment1:
    input:
        unpack(experiment1_inputs),
    output:
        classification=report(
            RESULTS / "exp1_classification.csv",
            caption="../report/exp1_classification.rst",
            category="Experiment 1",
        ),
        confusion=report(
            RESULTS / "exp1_confusion.csv",
            caption="../report/exp1_confusion.rst",
            category="Experiment 1",
        ),
    log:
        LOGS / "experiment1.log",
    benchmark:
        BENCH / "experiment1.tsv"
    conda:
        CONDA_ENV
    threads: 2
    resources:
        mem_mb=8000,
        runtime=120,
    params:
        exp1=CFG["exp1"],
        interactions=CFG["interactions"],
        seed=CFG["seed"],
    script:
        "../scripts/experiment1.py"
