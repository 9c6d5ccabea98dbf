# The perceptual studies (thesis 7.4-7.8) as static jsPsych experiments (issue #25):
# `snakemake --cores 2 results/study/psych/index.html` (or convo). Each study folder holds
# the stimulus videos it needs: experiment 2's psych smiles (rule amplitude_videos), the
# conversation stimuli and experiment 4's original-beside-predicted videos and the
# examples (the rules below, through fourdface.render), and jsPsych from the npm registry.


# The inputs of the rules below per data set, fixed by the manifest at parse time.
STUDY_SEQUENCES = {d: [s.sequence for s in MANIFEST.select(d)] for d in ("psych", "convo")}
STUDY_TABLES = {
    "psych": {"smiles": smiles_table("psych")},
    "convo": {"smiles": smiles_table("convo"), "interactions": rules.interactions.output[0]},
}
# Every sequence's own AAM, b-vectors and registered chunks (convo: and the interactions).
STUDY_PER_SEQUENCE = {
    d: {
        **STUDY_TABLES[d],
        "models": [aam_output("model", d, s, "per_sequence/") for s in sequences],
        "bvectors": [aam_output("bvectors", d, s, "per_sequence/") for s in sequences],
        "registered": [c for s in sequences for c in registered_sequence_chunks(d, s)],
    }
    for d, sequences in STUDY_SEQUENCES.items()
}
# The all-sequences AAM and its b-vectors.
STUDY_ALL_SEQUENCES = {
    d: {
        **STUDY_TABLES[d],
        "model": aam_output("model", d, "all"),
        "bvectors": aam_output("bvectors", d, "all"),
    }
    for d in STUDY_SEQUENCES
}
# A study's design, every video its trials show, and its examples.
STUDY_VIDEOS = {
    d: {
        "design": rules.study_design.output[0],
        "predicted": RESULTS / "videos" / d / "predicted",
        "realistic": RESULTS / "videos" / d / "examples" / "realistic.mp4",
        "unrealistic": RESULTS / "videos" / d / "examples" / "unrealistic.mp4",
    }
    for d in STUDY_SEQUENCES
}
STUDY_VIDEOS["psych"]["levels"] = [
    str(level).format(dataset="psych", sequence=s)
    for s in STUDY_SEQUENCES["psych"]
    for level in rules.amplitude_videos.output.levels
]
STUDY_VIDEOS["convo"]["interactions"] = RESULTS / "videos" / "convo" / "interactions"


# Experiment 2's convo stimuli (7.5): the frontchannel smile beside the backchannel at each
# amplitude level, the interaction's offset kept.
rule interaction_videos:
    input:
        **STUDY_PER_SEQUENCE["convo"],
    output:
        directory(RESULTS / "videos" / "convo" / "interactions"),
    log:
        LOGS / "interaction_videos.log",
    benchmark:
        BENCH / "interaction_videos.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        sequences=STUDY_SEQUENCES["convo"],
        exp2=SETTINGS.exp2,
        fps=MANIFEST.fps,
    script:
        "../scripts/study_interaction_videos.py"


# Experiment 4's stimuli (7.8): the original beside the predicted sequence (convo: the
# original interaction above the predicted one), from the all-sequences AAM.
rule predicted_videos:
    input:
        unpack(lambda wc: STUDY_ALL_SEQUENCES[wc.dataset]),
    output:
        directory(RESULTS / "videos" / "{dataset}" / "predicted"),
    log:
        LOGS / "predicted_videos" / "{dataset}.log",
    benchmark:
        BENCH / "predicted_videos" / "{dataset}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=60,
    params:
        dataset=lambda wc: wc.dataset,
        exp4=CFG["exp4"],
        imputation=CFG["exp3"]["imputation"],
        fps=MANIFEST.fps,
    script:
        "../scripts/study_predicted_videos.py"


# The examples shown before the task (7.5), not among the rated videos: the first smile
# (interaction) as captured, and exaggerated beyond the rated amplitudes.
rule study_examples:
    input:
        unpack(lambda wc: STUDY_PER_SEQUENCE[wc.dataset]),
    output:
        realistic=RESULTS / "videos" / "{dataset}" / "examples" / "realistic.mp4",
        unrealistic=RESULTS / "videos" / "{dataset}" / "examples" / "unrealistic.mp4",
    log:
        LOGS / "study_examples" / "{dataset}.log",
    benchmark:
        BENCH / "study_examples" / "{dataset}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        dataset=lambda wc: wc.dataset,
        sequences=lambda wc: STUDY_SEQUENCES[wc.dataset],
        exp2=SETTINGS.exp2,
        fps=MANIFEST.fps,
    script:
        "../scripts/study_examples.py"


# The study folder: open index.html through a web server (docs/study.md).
rule study_folder:
    input:
        unpack(lambda wc: STUDY_VIDEOS[wc.dataset]),
    output:
        index=RESULTS / "study" / "{dataset}" / "index.html",
        trials=report(
            RESULTS / "study" / "{dataset}" / "trials.csv",
            caption="../report/study_trials.rst",
            category="Perceptual studies",
        ),
    log:
        LOGS / "study_folder" / "{dataset}.log",
    benchmark:
        BENCH / "study_folder" / "{dataset}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    params:
        dataset=lambda wc: wc.dataset,
        videos=RESULTS / "videos",
        npm_cache=WORK / "study" / "npm",
    script:
        "../scripts/study_folder.py"
