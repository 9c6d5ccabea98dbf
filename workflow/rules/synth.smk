# The synthetic 4D capture data set (thesis 3.2-3.4 simulated): only when config
# `data_root` is null. Real captures are read from the data root as they are.

SYNTH_PARAMS = {"synth": CFG["synth"], "seed": CFG["seed"], "preset": PRESET}

if SYNTHETIC:

    rule synth_all:
        default_target: False
        input:
            synthetic_data_root,

    rule synth_manifest:
        output:
            manifest=DATA / "manifest.yaml",
            labels=DATA / "psych" / "labels.csv",
        log:
            LOGS / "synth_manifest.log",
        benchmark:
            BENCH / "synth_manifest.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        params:
            synth=SYNTH_PARAMS,
        script:
            "../scripts/synth_manifest.py"

    rule synth_psych_sequence:
        output:
            frames=directory(DATA / "psych" / "{sequence}"),
            annotation=DATA / "annotations" / "psych" / "{sequence}.csv",
            truth=directory(DATA / "truth" / "psych" / "{sequence}"),
        log:
            LOGS / "synth_psych_sequence" / "{sequence}.log",
        benchmark:
            BENCH / "synth_psych_sequence" / "{sequence}.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=60,
        params:
            synth=SYNTH_PARAMS,
        script:
            "../scripts/synth_sequence.py"

    rule synth_conversation:
        output:
            c1=DATA / "convo" / "{conv}" / "{conv}_C1.eaf",
            c2=DATA / "convo" / "{conv}" / "{conv}_C2.eaf",
        log:
            LOGS / "synth_conversation" / "{conv}.log",
        benchmark:
            BENCH / "synth_conversation" / "{conv}.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=500,
            runtime=5,
        params:
            synth=SYNTH_PARAMS,
        script:
            "../scripts/synth_conversation.py"

    rule synth_convo_side:
        output:
            frames=directory(DATA / "convo" / "{conv}" / "{conv}_{side}"),
            annotation=DATA / "annotations" / "convo" / "{conv}_{side}.csv",
            truth=directory(DATA / "truth" / "convo" / "{conv}_{side}"),
        log:
            LOGS / "synth_convo_side" / "{conv}_{side}.log",
        benchmark:
            BENCH / "synth_convo_side" / "{conv}_{side}.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=2000,
            runtime=240,
        params:
            synth=SYNTH_PARAMS,
        script:
            "../scripts/synth_sequence.py"
