# Mesh cleaning and the single-view Unified Texture Map (thesis 4.2-4.6), one job per
# chunk of frames; the per-sequence QC table applies the failed-frame rule of 4.7. The raw
# frames are read in the data root's units (manifest `units`) and cleaned into mm.


rule clean_chunk:
    input:
        frames=raw_frames,
    output:
        directory(work(layout.CLEAN_CHUNK)),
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
        mm_per_unit=MANIFEST.mm_per_unit,
        chunk=lambda wc: wc.chunk,
        chunk_frames=CHUNK,
        clean=SETTINGS.clean,
        utm=SETTINGS.utm,
    script:
        "../scripts/clean_chunk.py"


rule clean_qc:
    input:
        cleaned_chunks,
    output:
        work(layout.CLEAN_QC),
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


rule clean_all:
    default_target: False
    input:
        per_sequence(rules.clean_qc.output[0], MANIFEST.sequences),
