# 28-landmark tracking with 3D neighbourhood descriptors (thesis 5.5), forwards and
# backwards from the one annotated frame of each sequence.


rule track_sequence:
    input:
        clean=cleaned_chunks,
        qc=rules.clean_qc.output[0],
        annotation=annotation,
    output:
        work(layout.TRACK),
    log:
        LOGS / "track_sequence" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "track_sequence" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=120,
    params:
        track=SETTINGS.track,
        dense=SETTINGS.dense,
        frame=lambda wc: sequence_of(wc).annotated_frame,
    script:
        "../scripts/track_sequence.py"


if SYNTHETIC:

    rule track_eval:
        input:
            unpack(track_eval_inputs),
        output:
            errors=result(layout.TRACKING_ERRORS),
            summary=report(
                result(layout.TRACKING_SUMMARY),
                caption="../report/tracking_summary.rst",
                category="Tracking",
            ),
        log:
            LOGS / "track_eval" / "{dataset}.log",
        benchmark:
            BENCH / "track_eval" / "{dataset}.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=10,
        params:
            sequences=lambda wc: [s.sequence for s in MANIFEST.select(wc.dataset)],
            annotated=lambda wc: [s.annotated_frame for s in MANIFEST.select(wc.dataset)],
            psych=[s.sequence for s in MANIFEST.select("psych")],
            fps=MANIFEST.fps,
        script:
            "../scripts/track_eval.py"


# The 2D baseline the thesis argues against (5.5): the landmarks followed by optical flow
# on fixed-camera renders of the cleaned frames (drawn beside the 3D tracker in Fig. 5.17).
rule track_flow:
    input:
        clean=cleaned_chunks,
        qc=rules.clean_qc.output[0],
        annotation=annotation,
    output:
        work(layout.TRACK_FLOW),
    log:
        LOGS / "track_flow" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "track_flow" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=30,
    script:
        "../scripts/track_flow.py"


rule initialise_landmarks:
    input:
        unpack(initialisation_inputs),
    output:
        landmarks=work(layout.INIT_LANDMARKS),
        record=work(layout.INIT_RECORD),
    log:
        LOGS / "initialise_landmarks" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "initialise_landmarks" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        frame=lambda wc: sequence_of(wc).annotated_frame,
    script:
        "../scripts/initialise_landmarks.py"


# A real data root's annotation of a sequence, checked and converted from the manifest's
# `units` into mm: every rule reads this copy, never the data root's file.
rule import_annotation:
    input:
        data(layout.ANNOTATION),
    output:
        work(layout.IMPORTED_ANNOTATION),
    log:
        LOGS / "import_annotation" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "import_annotation" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=500,
        runtime=5,
    params:
        frame=lambda wc: sequence_of(wc).annotated_frame,
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/import_annotation.py"
