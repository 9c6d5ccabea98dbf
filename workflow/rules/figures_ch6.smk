# Thesis figures of chapter 6 drawn from the workflow's outputs (issue #24); each
# results/figures/figC_N_<slug>.png has its data as CSV beside it and a report caption.
# Every rule runs workflow/scripts/thesis_figure.py, which calls the entry point of
# fourdface.stages.figures_ch6 named as the rule with the rule's named inputs, outputs and
# params. Figures of one smile use the first psych sequence and its own AAM (as experiment
# 2 and Fig. 6.5 do); those of conversations the AAM of every convo smile frame.


# The smile of the one-smile figures: the first psych sequence with its own AAM (rule
# aam_per_sequence), as Fig. 6.5 (fig6_5_inputs) and experiment 2 use; none without psych.
CH6_SMILE = next(iter(MANIFEST.select("psych")), None)
CH6_MODEL = (
    {"model": aam_output("model", "psych", CH6_SMILE.sequence, "per_sequence/")}
    if CH6_SMILE
    else {}
)
CH6_BVECTORS = (
    {"bvectors": aam_output("bvectors", "psych", CH6_SMILE.sequence, "per_sequence/")}
    if CH6_SMILE
    else {}
)
CH6_REGISTERED = (
    {"registered": registered_sequence_chunks("psych", CH6_SMILE.sequence)}
    if CH6_SMILE
    else {}
)


rule fig6_1_unprojection:
    input:
        **CH6_MODEL,
        **CH6_BVECTORS,
        **CH6_REGISTERED,
    output:
        png=report(
            RESULTS / "figures" / "fig6_1_unprojection.png",
            caption="../report/fig6_1_unprojection.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_1_unprojection.csv",
    log:
        LOGS / "fig6_1_unprojection.log",
    benchmark:
        BENCH / "fig6_1_unprojection.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    script:
        "../scripts/thesis_figure.py"


rule fig6_2_mode:
    input:
        **CH6_MODEL,
    output:
        png=report(
            RESULTS / "figures" / "fig6_2_mode1.png",
            caption="../report/fig6_2_mode1.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_2_mode1.csv",
    log:
        LOGS / "fig6_2_mode.log",
    benchmark:
        BENCH / "fig6_2_mode.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    script:
        "../scripts/thesis_figure.py"


rule fig6_3_mean:
    input:
        model=aam_output("model", "convo", "all"),
    output:
        png=report(
            RESULTS / "figures" / "fig6_3_aam_mean.png",
            caption="../report/fig6_3_aam_mean.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_3_aam_mean.csv",
    log:
        LOGS / "fig6_3_mean.log",
    benchmark:
        BENCH / "fig6_3_mean.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    script:
        "../scripts/thesis_figure.py"


rule fig6_4_bvectors:
    input:
        **CH6_BVECTORS,
    output:
        png=report(
            RESULTS / "figures" / "fig6_4_smile_bvectors.png",
            caption="../report/fig6_4_smile_bvectors.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_4_smile_bvectors.csv",
    log:
        LOGS / "fig6_4_bvectors.log",
    benchmark:
        BENCH / "fig6_4_bvectors.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/thesis_figure.py"


rule fig6_6_modified_fit:
    input:
        **CH6_BVECTORS,
    output:
        png=report(
            RESULTS / "figures" / "fig6_6_modified_fit.png",
            caption="../report/fig6_6_modified_fit.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_6_modified_fit.csv",
    log:
        LOGS / "fig6_6_modified_fit.log",
    benchmark:
        BENCH / "fig6_6_modified_fit.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        degree=CFG["exp2"]["degree"],
        levels=[30, 170],
    script:
        "../scripts/thesis_figure.py"


rule fig6_7_bspline:
    input:
        **CH6_BVECTORS,
    output:
        png=report(
            RESULTS / "figures" / "fig6_7_bspline_fit.png",
            caption="../report/fig6_7_bspline_fit.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_7_bspline_fit.csv",
    log:
        LOGS / "fig6_7_bspline.log",
    benchmark:
        BENCH / "fig6_7_bspline.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        control_points=CFG["curves"]["bspline_control_points"],
    script:
        "../scripts/thesis_figure.py"


rule fig6_8_interactions:
    input:
        interactions=rules.interactions.output[0],
        smiles=smiles_table("convo"),
        bvectors=aam_output("bvectors", "convo", "all"),
    output:
        png=report(
            RESULTS / "figures" / "fig6_8_interaction_bvectors.png",
            caption="../report/fig6_8_interaction_bvectors.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_8_interaction_bvectors.csv",
    log:
        LOGS / "fig6_8_interactions.log",
    benchmark:
        BENCH / "fig6_8_interactions.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/thesis_figure.py"


rule fig6_10_durations:
    input:
        **CH6_BVECTORS,
    output:
        png=report(
            RESULTS / "figures" / "fig6_10_duration_levels.png",
            caption="../report/fig6_10_duration_levels.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_10_duration_levels.csv",
    log:
        LOGS / "fig6_10_durations.log",
    benchmark:
        BENCH / "fig6_10_durations.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        degree=CFG["exp2"]["degree"],
        levels=CFG["exp2"]["durations"],
    script:
        "../scripts/thesis_figure.py"


rule fig6_11_amplitudes:
    input:
        **CH6_BVECTORS,
    output:
        png=report(
            RESULTS / "figures" / "fig6_11_amplitude_levels.png",
            caption="../report/fig6_11_amplitude_levels.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_11_amplitude_levels.csv",
    log:
        LOGS / "fig6_11_amplitudes.log",
    benchmark:
        BENCH / "fig6_11_amplitudes.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        degree=CFG["exp2"]["degree"],
        levels=CFG["exp2"]["amplitudes"],
    script:
        "../scripts/thesis_figure.py"


rule fig6_12_peak_frames:
    input:
        **CH6_MODEL,
        **CH6_BVECTORS,
    output:
        png=report(
            RESULTS / "figures" / "fig6_12_peak_frames.png",
            caption="../report/fig6_12_peak_frames.rst",
            category="Figures",
            subcategory="Chapter 6",
        ),
        csv=RESULTS / "figures" / "fig6_12_peak_frames.csv",
    log:
        LOGS / "fig6_12_peak_frames.log",
    benchmark:
        BENCH / "fig6_12_peak_frames.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    params:
        degree=CFG["exp2"]["degree"],
        n_pcs=CFG["exp2"]["n_pcs"],
        levels=CFG["exp2"]["amplitudes"],
    script:
        "../scripts/thesis_figure.py"
# Every chapter 6 figure, 6.5 included (rule fig6_5_polynomial_fit, model.smk).
FIGURES_CH6 = [
    RESULTS / "figures" / "fig6_1_unprojection.png",
    RESULTS / "figures" / "fig6_2_mode1.png",
    RESULTS / "figures" / "fig6_3_aam_mean.png",
    RESULTS / "figures" / "fig6_4_smile_bvectors.png",
    RESULTS / "figures" / "fig6_5_polynomial_fit.png",
    RESULTS / "figures" / "fig6_6_modified_fit.png",
    RESULTS / "figures" / "fig6_7_bspline_fit.png",
    RESULTS / "figures" / "fig6_8_interaction_bvectors.png",
    RESULTS / "figures" / "fig6_10_duration_levels.png",
    RESULTS / "figures" / "fig6_11_amplitude_levels.png",
    RESULTS / "figures" / "fig6_12_peak_frames.png",
]
