# The synthetic 4D capture data set (thesis 3.2-3.4 simulated): only when config
# `data_root` is null. Real captures are read from the data root as they are.

if SYNTHETIC:

    rule synth_all:
        default_target: False
        input:
            synthetic_data_root,

    rule synth_manifest:
        output:
            manifest=data(layout.MANIFEST),
            labels=data(layout.PSYCH_LABELS),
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
            synth=SETTINGS.synth,
        script:
            "../scripts/synth_manifest.py"

    rule synth_psych_sequence:
        output:
            frames=directory(data(layout.PSYCH_FRAMES)),
            annotation=data(layout.ANNOTATION, dataset="psych"),
            truth=directory(data(layout.TRUTH, dataset="psych")),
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
            synth=SETTINGS.synth,
            dataset="psych",
            sequence=lambda wc: wc.sequence,
        script:
            "../scripts/synth_sequence.py"

    rule synth_conversation:
        output:
            c1=data(layout.CONVERSATION_EAF, side="C1"),
            c2=data(layout.CONVERSATION_EAF, side="C2"),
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
            synth=SETTINGS.synth,
            conv=lambda wc: wc.conv,
        script:
            "../scripts/synth_conversation.py"

    rule synth_convo_side:
        output:
            frames=directory(data(layout.CONVO_FRAMES)),
            annotation=data(layout.ANNOTATION, dataset="convo", sequence="{conv}_{side}"),
            truth=directory(data(layout.TRUTH, dataset="convo", sequence="{conv}_{side}")),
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
            synth=SETTINGS.synth,
            dataset="convo",
            sequence=lambda wc: f"{wc.conv}_{wc.side}",
        script:
            "../scripts/synth_sequence.py"
