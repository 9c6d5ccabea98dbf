# 3D AAMs of registered frames (thesis 6.3): for experiment 1, one per target subject
# built from all frames of the other subjects.


rule aam_without_subject:
    input:
        registered=lambda wc: registered_chunks(wc.dataset, exclude_subject=wc.subject),
        annotations=lambda wc: dataset_annotations(wc.dataset),
    output:
        WORK / "model" / "{dataset}" / "aam_without_{subject}.npz",
    log:
        LOGS / "aam_without_subject" / "{dataset}" / "{subject}.log",
    benchmark:
        BENCH / "aam_without_subject" / "{dataset}" / "{subject}.tsv"
    conda:
        CONDA_ENV
    threads: 2
    resources:
        mem_mb=8000,
        runtime=60,
    params:
        aam=CFG["aam"],
        interactions=CFG["interactions"],
    script:
        "../scripts/aam_build.py"
