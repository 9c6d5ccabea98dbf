# Mesh cleaning and the single-view Unified Texture Map (thesis 4.2-4.6), one job per
# chunk of frames; the per-sequence QC table applies the failed-frame rule of 4.7.


rule clean_all:
    default_target: False
    input:
        per_sequence(
            WORK / "clean" / "{dataset}" / "{sequence}" / "qc.csv", MANIFEST.sequences
        ),


rule clean_chunk:
    input:
        frames=raw_frames,
    output:
        directory(WORK / "clean" / "{dataset}" / "{sequence}" / "{chunk}"),
    log:
        LOGS / "clean_chunk" / "{dataset}" / "{sequence}" / "{chunk}.log",
    benchmark:
        BENCH / "clean_chunk" / "{dataset}" / "{sequence}" / "{chunk}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        sequence=sequence_of,
        data_root=DATA,
        chunk_frames=CHUNK,
        clean=CFG["clean"],
        utm=CFG["utm"],
    script:
        "../scripts/clean_chunk.py"


rule clean_qc:
    input:
        lambda wc: expand(
            WORK / "clean" / wc.dataset / wc.sequence / "{chunk}",
            chunk=sequence_chunks(wc.dataset, wc.sequence),
        ),
    output:
        WORK / "clean" / "{dataset}" / "{sequence}" / "qc.csv",
    log:
        LOGS / "clean_qc" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "clean_qc" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    script:
        "../scripts/clean_qc.py"
