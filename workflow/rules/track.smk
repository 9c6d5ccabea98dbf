# 28-landmark tracking with 3D neighbourhood descriptors (thesis 5.5), forwards and
# backwards from the one annotated frame of each sequence.


rule track_sequence:
    input:
        clean=cleaned_chunks,
        qc=WORK / "clean" / "{dataset}" / "{sequence}" / "qc.csv",
        annotation=annotation,
    output:
        WORK / "track" / "{dataset}" / "{sequence}.csv",
    log:
        LOGS / "track_sequence" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "track_sequence" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=60,
    params:
        track=CFG["track"],
    script:
        "../scripts/track_sequence.py"
