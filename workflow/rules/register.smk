# The registration mask and dense inter-subject registration (thesis 5.6): the mask warped
# by a thin-plate spline to each frame's tracked landmarks and snapped onto the surface
# (register.method: tps), or to the annotated frame's only and carried from there to every
# frame by the dense within-sequence map (dense); the annotated frames' landmarks are then
# the mean of their subject's annotations (rule subject_annotations, register.annotation).


rule subject_annotations:
    input:
        unpack(subject_annotation_inputs),
    output:
        directory(work(layout.SUBJECT_ANNOTATIONS)),
    log:
        LOGS / "subject_annotations" / "{subject}.log",
    benchmark:
        BENCH / "subject_annotations" / "{subject}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        sequences=lambda wc: subject_sequences(wc.subject),
        dense=SETTINGS.dense,
    script:
        "../scripts/subject_annotations.py"


rule registration_mask:
    input:
        unpack(registration_mask_inputs),
    output:
        mask=work(layout.MASK),
        landmarks=work(layout.MASK_LANDMARKS),
        coverage=work(layout.MASK_COVERAGE),
        source=work(layout.MASK_SOURCE),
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
        register=SETTINGS.register,
        sequence=mask_sequence(),
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/registration_mask.py"


rule register_chunk:
    input:
        clean=cleaned_chunks,
        qc=rules.clean_qc.output[0],
        tracks=register_landmarks,
        mask=rules.registration_mask.output.mask,
        mask_landmarks=rules.registration_mask.output.landmarks,
        smiles=registered_smiles,
        subject_annotations=subject_annotations_of,
    output:
        directory(work(layout.REGISTER_CHUNK)),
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
        sequence=sequence_of,
        chunk=lambda wc: wc.chunk,
        chunk_frames=CHUNK,
        register=SETTINGS.register,
        dense=SETTINGS.dense,
    script:
        "../scripts/register_chunk.py"


rule register_all:
    default_target: False
    input:
        per_chunk(rules.register_chunk.output[0], MANIFEST.sequences),


if SYNTHETIC:

    rule registration_eval:
        input:
            unpack(registration_eval_inputs),
        output:
            frames=result(layout.REGISTRATION_ERRORS),
            summary=result(layout.REGISTRATION_SUMMARY),
        log:
            LOGS / "registration_eval" / "{dataset}.log",
        benchmark:
            BENCH / "registration_eval" / "{dataset}.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=30,
        params:
            sequences=lambda wc: MANIFEST.select(wc.dataset),
            data_root=DATA,
            reference=mask_sequence(),
        script:
            "../scripts/registration_eval.py"
