# The experiments of thesis chapter 7 as targets; tables are tidy CSV under results/.
# Smiles and interactions come from the annotations (3.4, 3.3.2, 6.5.2); b-vectors from
# the AAMs of rules/model.smk (per target subject for experiment 1, all sequences for
# experiments 3 and 4).


rule smile_table:
    input:
        manifest=DATA / "manifest.yaml",
        annotations=lambda wc: dataset_annotations(wc.dataset),
    output:
        WORK / "model" / "{dataset}" / "smiles.csv",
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
        interactions=CFG["interactions"],
    script:
        "../scripts/smile_table.py"


rule interactions:
    input:
        manifest=DATA / "manifest.yaml",
        smiles=WORK / "model" / "convo" / "smiles.csv",
    output:
        WORK / "model" / "convo" / "interactions.csv",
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
        interactions=CFG["interactions"],
    script:
        "../scripts/interactions.py"


rule table7_1:
    input:
        manifest=DATA / "manifest.yaml",
        psych_smiles=WORK / "model" / "psych" / "smiles.csv",
        convo_smiles=WORK / "model" / "convo" / "smiles.csv",
        interactions=WORK / "model" / "convo" / "interactions.csv",
    output:
        report(
            RESULTS / "tables" / "table7_1_sequences.csv",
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
            RESULTS / "exp1_classification.csv",
            caption="../report/exp1_classification.rst",
            category="Experiment 1",
        ),
        confusion=report(
            RESULTS / "exp1_confusion.csv",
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
        exp1=CFG["exp1"],
    script:
        "../scripts/experiment1.py"


rule experiment3:
    input:
        convo_smiles=WORK / "model" / "convo" / "smiles.csv",
        interactions=WORK / "model" / "convo" / "interactions.csv",
        convo_bvectors=WORK / "model" / "convo" / "bvectors_all.csv",
        exp1_confusion=RESULTS / "exp1_confusion.csv",
    output:
        report(
            RESULTS / "exp3_predicted_classification.csv",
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
        exp1=CFG["exp1"],
        exp3=CFG["exp3"],
    script:
        "../scripts/experiment3.py"


rule experiment4:
    input:
        psych_smiles=WORK / "model" / "psych" / "smiles.csv",
        convo_smiles=WORK / "model" / "convo" / "smiles.csv",
        interactions=WORK / "model" / "convo" / "interactions.csv",
        psych_bvectors=WORK / "model" / "psych" / "bvectors_all.csv",
        convo_bvectors=WORK / "model" / "convo" / "bvectors_all.csv",
    output:
        similarity=report(
            RESULTS / "exp4_predicted_similarity.csv",
            caption="../report/exp4_predicted_similarity.rst",
            category="Experiment 4",
        ),
        curves_csv=RESULTS / "figures" / "fig7_11_14_predicted_curves.csv",
        curves_png=report(
            RESULTS / "figures" / "fig7_11_14_predicted_curves.png",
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
        exp3=CFG["exp3"],
        exp4=CFG["exp4"],
    script:
        "../scripts/experiment4.py"


rule experiment2:
    input:
        psych_smiles=WORK / "model" / "psych" / "smiles.csv",
        convo_smiles=WORK / "model" / "convo" / "smiles.csv",
        interactions=WORK / "model" / "convo" / "interactions.csv",
        psych_bvectors=WORK / "model" / "psych" / "bvectors_all.csv",
        convo_bvectors=WORK / "model" / "convo" / "bvectors_all.csv",
    output:
        measures=RESULTS / "exp2_amplitude_measures.csv",
        summary=report(
            RESULTS / "exp2_amplitude_summary.csv",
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
        exp2=CFG["exp2"],
    script:
        "../scripts/experiment2.py"


rule study_design:
    input:
        psych_smiles=WORK / "model" / "psych" / "smiles.csv",
        convo_smiles=WORK / "model" / "convo" / "smiles.csv",
        interactions=WORK / "model" / "convo" / "interactions.csv",
    output:
        report(
            RESULTS / "stimuli" / "study_design.csv",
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
        exp2=CFG["exp2"],
        seed=CFG["seed"],
    script:
        "../scripts/study_design.py"
