# 3D AAMs of registered smile frames (thesis 6.3) and the b-vectors of every smile frame:
# one per target subject built from the other subjects (experiment 1), one of all
# sequences (experiments 3-4) and one per sequence (experiment 2). Each reads the data
# set's smile table (which frames are smiles) and the registered chunks.


rule aam_without_subject:
    input:
        unpack(aam_inputs),
    output:
        model=WORK / "model" / "{dataset}" / "aam_without_{subject}.npz",
        bvectors=WORK / "model" / "{dataset}" / "bvectors_without_{subject}.csv",
    log:
        LOGS / "aam_without_subject" / "{dataset}" / "{subject}.log",
    benchmark:
        BENCH / "aam_without_subject" / "{dataset}" / "{subject}.tsv"
    conda:
        CONDA_ENV
    # one core: a build waits on reading its frames about as long as it computes
    # (benchmarks/smile_aam.py), so two builds share two cores better than one uses both
    threads: 1
    resources:
        mem_mb=8000,
        runtime=60,
    params:
        aam=CFG["aam"],
        seed=CFG["seed"],
    script:
        "../scripts/aam_build.py"


rule aam_all_sequences:
    input:
        unpack(aam_inputs),
    output:
        model=WORK / "model" / "{dataset}" / "aam_all.npz",
        bvectors=WORK / "model" / "{dataset}" / "bvectors_all.csv",
    log:
        LOGS / "aam_all_sequences" / "{dataset}.log",
    benchmark:
        BENCH / "aam_all_sequences" / "{dataset}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=8000,
        runtime=60,
    params:
        aam=CFG["aam"],
        seed=CFG["seed"],
    script:
        "../scripts/aam_build.py"


rule aam_per_sequence:
    input:
        unpack(sequence_aam_inputs),
    output:
        model=WORK / "model" / "{dataset}" / "per_sequence" / "aam_{sequence}.npz",
        bvectors=WORK
        / "model"
        / "{dataset}"
        / "per_sequence"
        / "bvectors_{sequence}.csv",
    log:
        LOGS / "aam_per_sequence" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "aam_per_sequence" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        aam=CFG["aam"],
        seed=CFG["seed"],
    script:
        "../scripts/aam_build.py"


# Experiment 2's stimuli of one sequence (6.5.1, 7.5): its registered frames and its
# smile at every amplitude level, unprojected from its own AAM and rendered at the
# capture rate with a fixed camera and light.
rule amplitude_videos:
    input:
        model=rules.aam_per_sequence.output.model,
        bvectors=rules.aam_per_sequence.output.bvectors,
        registered=lambda wc: registered_sequence_chunks(wc.dataset, wc.sequence),
    output:
        registered=RESULTS / "videos" / "{dataset}" / "{sequence}_registered.mp4",
        levels=expand(
            str(
                RESULTS
                / "videos"
                / "{{dataset}}"
                / "{{sequence}}_amplitude{level}.mp4"
            ),
            level=CFG["exp2"]["amplitudes"],
        ),
        stills=RESULTS / "videos" / "{dataset}" / "{sequence}_peak_frames.png",
    log:
        LOGS / "amplitude_videos" / "{dataset}" / "{sequence}.log",
    benchmark:
        BENCH / "amplitude_videos" / "{dataset}" / "{sequence}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        exp2=CFG["exp2"],
        fps=MANIFEST.fps,
    script:
        "../scripts/amplitude_videos.py"


rule fig6_5_polynomial_fit:
    input:
        unpack(fig6_5_inputs),
    output:
        png=report(
            RESULTS / "figures" / "fig6_5_polynomial_fit.png",
            caption="../report/fig6_5_polynomial_fit.rst",
            category="Modelling",
        ),
        csv=RESULTS / "figures" / "fig6_5_polynomial_fit.csv",
        errors=RESULTS / "figures" / "fig6_5_fit_errors.csv",
    log:
        LOGS / "fig6_5_polynomial_fit.log",
    benchmark:
        BENCH / "fig6_5_polynomial_fit.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        degree=CFG["exp2"]["degree"],
        n_pcs=CFG["exp2"]["n_pcs"],
        control_points=CFG["curves"]["bspline_control_points"],
    script:
        "../scripts/fig6_5_polynomial_fit.py"
