# Thesis figures of chapter 7 drawn from the workflow's outputs (issue #24); each
# results/figures/figC_N_<slug>.png has its data as CSV beside it and a report caption.

FIGURES_CH7 = [
    RESULTS / "figures" / "fig7_1_registration_mask.png",
    RESULTS / "figures" / "fig7_2_psych_modified_trial.png",
    RESULTS / "figures" / "fig7_3_psych_ratings.png",
    RESULTS / "figures" / "fig7_4_expression_per_group.png",
    RESULTS / "figures" / "fig7_5_expression_details.png",
    RESULTS / "figures" / "fig7_6_image_per_group.png",
    RESULTS / "figures" / "fig7_7_image_details.png",
    RESULTS / "figures" / "fig7_8_convo_modified_trial.png",
    RESULTS / "figures" / "fig7_9_convo_ratings.png",
    RESULTS / "figures" / "fig7_10_coupled_vectors.png",
    RESULTS / "figures" / "fig7_11_14_predicted_curves.png",
    RESULTS / "figures" / "fig7_15_psych_predicted_trial.png",
    RESULTS / "figures" / "fig7_16_convo_predicted_trial.png",
]


# The amplitude level the screenshots of experiment 2 show: 130 % (else the largest).
FIG7_SHOWN_LEVEL = 130 if 130 in CFG["exp2"]["amplitudes"] else max(CFG["exp2"]["amplitudes"])


rule fig7_1_registration_mask:
    input:
        unpack(mask_inputs),
        mask=rules.registration_mask.output.mask,
        mask_landmarks=rules.registration_mask.output.landmarks,
        mask_source=rules.registration_mask.output.source,
    output:
        png=report(
            RESULTS / "figures" / "fig7_1_registration_mask.png",
            caption="../report/fig7_1_registration_mask.rst",
            category="Experiments",
        ),
        csv=RESULTS / "figures" / "fig7_1_registration_mask.csv",
    log:
        LOGS / "fig7_1_registration_mask.log",
    benchmark:
        BENCH / "fig7_1_registration_mask.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/fig7_1_registration_mask.py"


rule fig7_2_psych_modified_trial:
    input:
        video=lambda wc: RESULTS
        / "videos"
        / "psych"
        / f"{MANIFEST.select('psych')[0].sequence}_amplitude{FIG7_SHOWN_LEVEL}.mp4",
        design=rules.study_design.output[0],
    output:
        png=report(
            RESULTS / "figures" / "fig7_2_psych_modified_trial.png",
            caption="../report/fig7_2_psych_modified_trial.rst",
            category="Experiment 2",
        ),
        csv=RESULTS / "figures" / "fig7_2_psych_modified_trial.csv",
    log:
        LOGS / "fig7_2_psych_modified_trial.log",
    benchmark:
        BENCH / "fig7_2_psych_modified_trial.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        videos=RESULTS / "videos",
        dataset="psych",
        experiment=2,
        stimulus=lambda wc: f"psych_{MANIFEST.select('psych')[0].sequence}_e2_{FIG7_SHOWN_LEVEL}",
        level=None,
    script:
        "../scripts/fig7_study_trial.py"


# Thesis Fig. 7.8: a conversation stimulus (rule interaction_videos) at the shown level.
rule fig7_8_convo_modified_trial:
    input:
        video=RESULTS / "videos" / "convo" / "interactions",
        design=rules.study_design.output[0],
    output:
        png=report(
            RESULTS / "figures" / "fig7_8_convo_modified_trial.png",
            caption="../report/fig7_8_convo_modified_trial.rst",
            category="Experiment 2",
        ),
        csv=RESULTS / "figures" / "fig7_8_convo_modified_trial.csv",
    log:
        LOGS / "fig7_8_convo_modified_trial.log",
    benchmark:
        BENCH / "fig7_8_convo_modified_trial.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        videos=RESULTS / "videos",
        dataset="convo",
        experiment=2,
        stimulus=None,
        level=str(FIG7_SHOWN_LEVEL),
    script:
        "../scripts/fig7_study_trial.py"


# Thesis Figs. 7.15 and 7.16: experiment 4 stimuli (rule predicted_videos).
rule fig7_15_psych_predicted_trial:
    input:
        video=RESULTS / "videos" / "psych" / "predicted",
        design=rules.study_design.output[0],
    output:
        png=report(
            RESULTS / "figures" / "fig7_15_psych_predicted_trial.png",
            caption="../report/fig7_15_psych_predicted_trial.rst",
            category="Experiment 4",
        ),
        csv=RESULTS / "figures" / "fig7_15_psych_predicted_trial.csv",
    log:
        LOGS / "fig7_15_psych_predicted_trial.log",
    benchmark:
        BENCH / "fig7_15_psych_predicted_trial.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        videos=RESULTS / "videos",
        dataset="psych",
        experiment=4,
        stimulus=None,
        level=None,
    script:
        "../scripts/fig7_study_trial.py"


rule fig7_16_convo_predicted_trial:
    input:
        video=RESULTS / "videos" / "convo" / "predicted",
        design=rules.study_design.output[0],
    output:
        png=report(
            RESULTS / "figures" / "fig7_16_convo_predicted_trial.png",
            caption="../report/fig7_16_convo_predicted_trial.rst",
            category="Experiment 4",
        ),
        csv=RESULTS / "figures" / "fig7_16_convo_predicted_trial.csv",
    log:
        LOGS / "fig7_16_convo_predicted_trial.log",
    benchmark:
        BENCH / "fig7_16_convo_predicted_trial.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        videos=RESULTS / "videos",
        dataset="convo",
        experiment=4,
        stimulus=None,
        level=None,
    script:
        "../scripts/fig7_study_trial.py"


rule fig7_10_coupled_vectors:
    input:
        convo_smiles=smiles_table("convo"),
        interactions=rules.interactions.output[0],
        convo_bvectors=aam_output("bvectors", "convo", "all"),
    output:
        png=report(
            RESULTS / "figures" / "fig7_10_coupled_vectors.png",
            caption="../report/fig7_10_coupled_vectors.rst",
            category="Experiment 3",
        ),
        csv=RESULTS / "figures" / "fig7_10_coupled_vectors.csv",
    log:
        LOGS / "fig7_10_coupled_vectors.log",
    benchmark:
        BENCH / "fig7_10_coupled_vectors.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        exp3=CFG["exp3"],
    script:
        "../scripts/fig7_10_coupled_vectors.py"


# No perceptual study has been run on this data: the ratings figures are drawn from a
# SIMULATED ratings file (participants SIMULATED-..., column simulated = True), never a
# result; each figure says so.
rule simulated_ratings:
    input:
        design=RESULTS / "stimuli" / "study_design.csv",
    output:
        RESULTS / "stimuli" / "SIMULATED_ratings.csv",
    log:
        LOGS / "simulated_ratings.log",
    benchmark:
        BENCH / "simulated_ratings.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        seed=CFG["seed"],
    script:
        "../scripts/fig7_simulated_ratings.py"


rule fig7_3_7_psych_ratings:
    input:
        ratings=rules.simulated_ratings.output[0],
    output:
        fig7_3_psych_ratings_png=report(
            RESULTS / "figures" / "fig7_3_psych_ratings.png",
            caption="../report/fig7_3_psych_ratings.rst",
            category="Experiment 2 (simulated ratings)",
        ),
        fig7_3_psych_ratings_csv=RESULTS / "figures" / "fig7_3_psych_ratings.csv",
        fig7_4_expression_per_group_png=report(
            RESULTS / "figures" / "fig7_4_expression_per_group.png",
            caption="../report/fig7_4_expression_per_group.rst",
            category="Experiment 2 (simulated ratings)",
        ),
        fig7_4_expression_per_group_csv=RESULTS / "figures" / "fig7_4_expression_per_group.csv",
        fig7_5_expression_details_png=report(
            RESULTS / "figures" / "fig7_5_expression_details.png",
            caption="../report/fig7_5_expression_details.rst",
            category="Experiment 2 (simulated ratings)",
        ),
        fig7_5_expression_details_csv=RESULTS / "figures" / "fig7_5_expression_details.csv",
        fig7_6_image_per_group_png=report(
            RESULTS / "figures" / "fig7_6_image_per_group.png",
            caption="../report/fig7_6_image_per_group.rst",
            category="Experiment 2 (simulated ratings)",
        ),
        fig7_6_image_per_group_csv=RESULTS / "figures" / "fig7_6_image_per_group.csv",
        fig7_7_image_details_png=report(
            RESULTS / "figures" / "fig7_7_image_details.png",
            caption="../report/fig7_7_image_details.rst",
            category="Experiment 2 (simulated ratings)",
        ),
        fig7_7_image_details_csv=RESULTS / "figures" / "fig7_7_image_details.csv",
    log:
        LOGS / "fig7_3_7_psych_ratings.log",
    benchmark:
        BENCH / "fig7_3_7_psych_ratings.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        dataset="psych",
        figures={
            "levels": "fig7_3_psych_ratings",
            "groups_expression": "fig7_4_expression_per_group",
            "details_expression": "fig7_5_expression_details",
            "groups_image": "fig7_6_image_per_group",
            "details_image": "fig7_7_image_details",
        },
    script:
        "../scripts/fig7_ratings.py"


rule fig7_9_convo_ratings:
    input:
        ratings=rules.simulated_ratings.output[0],
    output:
        fig7_9_convo_ratings_png=report(
            RESULTS / "figures" / "fig7_9_convo_ratings.png",
            caption="../report/fig7_9_convo_ratings.rst",
            category="Experiment 2 (simulated ratings)",
        ),
        fig7_9_convo_ratings_csv=RESULTS / "figures" / "fig7_9_convo_ratings.csv",
    log:
        LOGS / "fig7_9_convo_ratings.log",
    benchmark:
        BENCH / "fig7_9_convo_ratings.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        dataset="convo",
        figures={"levels": "fig7_9_convo_ratings"},
    script:
        "../scripts/fig7_ratings.py"
