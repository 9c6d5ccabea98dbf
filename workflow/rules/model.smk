# 3D AAMs of registered smile frames (thesis 6.3) and the b-vectors of every smile frame,
# one rule for every model ({model}): `without_{subject}`, one per target subject built
# from the other subjects (experiment 1); `all`, of all sequences (experiments 2-4); and,
# with {scope} `per_sequence/`, a sequence's own (experiment 2's stimuli). Each reads the
# data set's smile table (which frames are smiles) and the registered chunks.


rule aam:
    input:
        unpack(aam_inputs),
    output:
        model=work(layout.AAM),
        bvectors=work(layout.BVECTORS),
    log:
        LOGS / "aam" / "{dataset}" / "{scope}{model}.log",
    benchmark:
        BENCH / "aam" / "{dataset}" / "{scope}{model}.tsv"
    conda:
        CONDA_ENV
    # one core: a build waits on reading its frames about as long as it computes
    # (benchmarks/smile_aam.py), so two builds share two cores better than one uses both
    threads: 1
    resources:
        mem_mb=lambda wc: 4000 if wc.scope else 8000,
        runtime=lambda wc: 30 if wc.scope else 60,
    params:
        dataset=lambda wc: wc.dataset,
        model=lambda wc: wc.model,
        scope=lambda wc: wc.scope,
        aam=SETTINGS.aam,
        seed=SETTINGS.seed,
    script:
        "../scripts/aam.py"


# Experiment 2's stimuli of one sequence (6.5.1, 7.5): its registered frames and its
# smile at every amplitude level, unprojected from its own AAM and rendered at the
# capture rate with a fixed camera and light.
rule amplitude_videos:
    input:
        model=lambda wc: aam_output("model", wc.dataset, wc.sequence, "per_sequence/"),
        bvectors=lambda wc: aam_output("bvectors", wc.dataset, wc.sequence, "per_sequence/"),
        registered=lambda wc: registered_sequence_chunks(wc.dataset, wc.sequence),
    output:
        registered=result(layout.REGISTERED_VIDEO),
        levels=expand(
            result(layout.AMPLITUDE_VIDEO),
            level=SETTINGS.exp2.amplitudes,
            allow_missing=True,
        ),
        stills=result(layout.PEAK_FRAMES),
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
        exp2=SETTINGS.exp2,
        fps=MANIFEST.fps,
    script:
        "../scripts/amplitude_videos.py"
