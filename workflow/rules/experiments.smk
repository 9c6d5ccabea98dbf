# The experiments of thesis chapter 7 as targets; tables are tidy CSV under results/.
# Smiles and interactions come from the annotations (3.4, 3.3.2, 6.5.2); b-vectors from
# the AAMs of rules/model.smk (per target subject for experiment 1, all sequences for
# experiments 2-4).


rule smile_table:
    input:
        manifest=data(layout.MANIFEST),
        annotations=lambda wc: dataset_annotations(wc.dataset),
    output:
        work(layout.SMILES),
    log:
        LOGS / "smile_table" / "{dataset}.log",
    benchmark:
        BENCH / "smile_table" / "{dataset}.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        dataset=lambda wc: wc.dataset,
        interactions=SETTINGS.interactions,
    script:
        "../scripts/smile_table.py"


rule interactions:
    input:
        manifest=data(layout.MANIFEST),
        smiles=smiles_table("convo"),
    output:
        work(layout.INTERACTIONS),
    log:
        LOGS / "interactions.log",
    benchmark:
        BENCH / "interactions.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        interactions=SETTINGS.interactions,
    script:
        "../scripts/interactions.py"


rule table7_1:
    input:
        unpack(table7_1_inputs),
    output:
        report(
            result(layout.TABLE7_1),
            caption="../report/table7_1_sequences.rst",
            category="Experiments",
        ),
    log:
        LOGS / "table7_1.log",
    benchmark:
        BENCH / "table7_1.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/table7_1.py"


rule experiment1:
    input:
        unpack(experiment1_inputs),
    output:
        classification=report(
            result(layout.EXP1_CLASSIFICATION),
            caption="../report/exp1_classification.rst",
            category="Experiment 1",
        ),
        confusion=report(
            result(layout.EXP1_CONFUSION),
            caption="../report/exp1_confusion.rst",
            category="Experiment 1",
        ),
    log:
        LOGS / "experiment1.log",
    benchmark:
        BENCH / "experiment1.tsv"
    conda:
        CONDA_ENV
    threads: 2
    resources:
        mem_mb=8000,
        runtime=120,
    params:
        exp1=SETTINGS.exp1,
    script:
        "../scripts/experiment1.py"


rule experiment3:
    input:
        convo_smiles=smiles_table("convo"),
        interactions=rules.interactions.output[0],
        convo_bvectors=aam_output("bvectors", "convo", "all"),
        exp1_confusion=rules.experiment1.output.confusion,
    output:
        report(
            result(layout.EXP3_CLASSIFICATION),
            caption="../report/exp3_predicted_classification.rst",
            category="Experiment 3",
        ),
    log:
        LOGS / "experiment3.log",
    benchmark:
        BENCH / "experiment3.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        exp1=SETTINGS.exp1,
        exp3=SETTINGS.exp3,
    script:
        "../scripts/experiment3.py"


rule experiment4:
    input:
        unpack(all_sequence_inputs),
    output:
        similarity=report(
            result(layout.EXP4_SIMILARITY),
            caption="../report/exp4_predicted_similarity.rst",
            category="Experiment 4",
        ),
        curves_csv=result(layout.EXP4_CURVES_CSV),
        curves_png=report(
            result(layout.EXP4_CURVES_PNG),
            caption="../report/fig7_11_14_predicted_curves.rst",
            category="Experiment 4",
        ),
    log:
        LOGS / "experiment4.log",
    benchmark:
        BENCH / "experiment4.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        # its imputation is experiment 3's (7.6: both impute PC by PC)
        exp4=SETTINGS.exp4,
    script:
        "../scripts/experiment4.py"


rule experiment2:
    input:
        unpack(all_sequence_inputs),
    output:
        measures=result(layout.EXP2_MEASURES),
        summary=report(
            result(layout.EXP2_SUMMARY),
            caption="../report/exp2_amplitude_summary.rst",
            category="Experiment 2",
        ),
    log:
        LOGS / "experiment2.log",
    benchmark:
        BENCH / "experiment2.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        exp2=SETTINGS.exp2,
    script:
        "../scripts/experiment2.py"


rule study_design:
    input:
        psych_smiles=smiles_table("psych"),
        convo_smiles=smiles_table("convo"),
        interactions=rules.interactions.output[0],
    output:
        report(
            result(layout.STUDY_DESIGN),
            caption="../report/study_design.rst",
            category="Experiments 2 and 4",
        ),
    log:
        LOGS / "study_design.log",
    benchmark:
        BENCH / "study_design.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        exp2=SETTINGS.exp2,
        seed=SETTINGS.seed,
    script:
        "../scripts/study_design.py"
