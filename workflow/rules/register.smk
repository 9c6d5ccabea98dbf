# The registration mask and dense inter-subject registration (thesis 5.6): thin-plate
# spline warp of the mask to each frame's tracked landmarks, snapped onto the surface.


rule registration_mask:
    input:
        unpack(mask_inputs),
    output:
        mask=WORK / "register" / "mask.obj",
        landmarks=WORK / "register" / "mask_landmarks.csv",
    log:
        LOGS / "registration_mask.log",
    benchmark:
        BENCH / "registration_mask.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        register=CFG["register"],
    script:
        "../scripts/registration_mask.py"


rule register_chunk:
    input:
        clean=WORK / "clean" / "{dataset}" / "{sequence}" / "{chunk}",
        qc=WORK / "clean" / "{dataset}" / "{sequence}" / "qc.csv",
        tracks=WORK / "track" / "{dataset}" / "{sequence}.csv",
        mask=rules.registration_mask.output.mask,
        mask_landmarks=rules.registration_mask.output.landmarks,
    output:
        directory(WORK / "register" / "{dataset}" / "{sequence}" / "{chunk}"),
    log:
        LOGS / "register_chunk" / "{dataset}" / "{sequence}" / "{chunk}.log",
    benchmark:
        BENCH / "register_chunk" / "{dataset}" / "{sequence}" / "{chunk}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    params:
        chunk_frames=CHUNK,
        register=CFG["register"],
    script:
        "../scripts/register_chunk.py"
