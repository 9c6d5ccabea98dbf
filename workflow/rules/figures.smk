# The thesis figures, one wildcard rule per kind of figure job: the figure list, each
# figure's kind, report category, resources, inputs and params are the table of
# fourdface.figure_table (planned from the manifest by FigurePlan). Each figure
# results/figures/<name>.png has the CSV of its data beside it and its caption in
# report/<name>.rst. `snakemake --cores 2 figures` draws every one (not part of the
# default target) and the contact sheet of them all; docs/figures.md lists them.

from fourdface import figure_table
from fourdface.figure_table import BY_NAME, FigurePlan

FIGURES = FigurePlan(
    manifest=MANIFEST,
    used=USED,
    support=SUPPORT,
    settings=SETTINGS,
    data=DATA,
    work=WORK,
    results=RESULTS,
    annotation=annotation_file,
    landmarks=lambda seq: landmarks_file(seq.dataset, seq.sequence),
    mask_frame=mask_inputs(None),
)
# The captions, read once: a figure rule's report caption is its figure's (report/figure.rst
# shows params.caption).
REPORT = Path(str(workflow.current_basedir)).parent / "report"
CAPTIONS = {f.name: (REPORT / f"{f.name}.rst").read_text() for f in figure_table.FIGURES}


# Every figure drawn by an entry point of fourdface.stages.figures_chC
# (workflow/scripts/thesis_figure.py: fourdface.stages.figures.draw_figure).
rule thesis_figure:
    input:
        unpack(FIGURES.inputs),
    output:
        png=report(
            result(layout.FIGURE),
            caption="../report/figure.rst",
            category=figure_table.category,
            subcategory=figure_table.subcategory,
        ),
        csv=result(layout.FIGURE_DATA),
    log:
        LOGS / "figures" / "{figure}.log",
    benchmark:
        BENCH / "figures" / "{figure}.tsv"
    wildcard_constraints:
        figure=figure_table.pattern("thesis_figure", SYNTHETIC),
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=figure_table.mem_mb,
        runtime=figure_table.runtime,
    params:
        caption=lambda wc: CAPTIONS[wc.figure],
        figure=figure_table.entry_point,
        named=FIGURES.params,
    script:
        "../scripts/thesis_figure.py"


# Figs. 7.2, 7.8, 7.15 and 7.16: a trial of the web study as a rater sees it (the study
# design and the stimulus videos of rules amplitude_videos, interaction_videos and
# predicted_videos).
rule study_trial:
    input:
        unpack(FIGURES.inputs),
    output:
        png=report(
            result(layout.FIGURE),
            caption="../report/figure.rst",
            category=figure_table.category,
            subcategory=figure_table.subcategory,
        ),
        csv=result(layout.FIGURE_DATA),
    log:
        LOGS / "figures" / "{figure}.log",
    benchmark:
        BENCH / "figures" / "{figure}.tsv"
    wildcard_constraints:
        figure=figure_table.pattern("study_trial", SYNTHETIC),
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=figure_table.mem_mb,
        runtime=figure_table.runtime,
    params:
        caption=lambda wc: CAPTIONS[wc.figure],
        trial=FIGURES.params,
    script:
        "../scripts/fig7_study_trial.py"


# No perceptual study has been run on this data: the ratings figures are drawn from a
# SIMULATED ratings file (participants SIMULATED-..., column simulated = True), never a
# result; each figure says so.
rule simulated_ratings:
    input:
        design=result(layout.STUDY_DESIGN),
    output:
        result(layout.SIMULATED_RATINGS),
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
        seed=SETTINGS.seed,
    script:
        "../scripts/fig7_simulated_ratings.py"


# Figs. 7.3-7.7 (psych) and 7.9 (convo): experiment 2's ratings, one panel each.
rule ratings:
    input:
        unpack(FIGURES.inputs),
    output:
        png=report(
            result(layout.FIGURE),
            caption="../report/figure.rst",
            category=figure_table.category,
            subcategory=figure_table.subcategory,
        ),
        csv=result(layout.FIGURE_DATA),
    log:
        LOGS / "figures" / "{figure}.log",
    benchmark:
        BENCH / "figures" / "{figure}.tsv"
    wildcard_constraints:
        figure=figure_table.pattern("ratings", SYNTHETIC),
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=figure_table.mem_mb,
        runtime=figure_table.runtime,
    params:
        caption=lambda wc: CAPTIONS[wc.figure],
        panel=FIGURES.params,
    script:
        "../scripts/fig7_ratings.py"


# Figs. 3.12 (the synthetic data set) and 4.20 (one frame before and after pre-processing):
# a script each.
rule figure_script:
    input:
        unpack(FIGURES.inputs),
    output:
        png=report(
            result(layout.FIGURE),
            caption="../report/figure.rst",
            category=figure_table.category,
            subcategory=figure_table.subcategory,
        ),
        csv=result(layout.FIGURE_DATA),
    log:
        LOGS / "figures" / "{figure}.log",
    benchmark:
        BENCH / "figures" / "{figure}.tsv"
    wildcard_constraints:
        figure=figure_table.pattern("figure_script", SYNTHETIC),
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=figure_table.mem_mb,
        runtime=figure_table.runtime,
    params:
        caption=lambda wc: CAPTIONS[wc.figure],
        named=FIGURES.params,
    script:
        "../scripts/{wildcards.figure}.py"


# Fig. 6.5, with its fit errors beside its data.
FIG6_5 = FIGURES.job("fig6_5_polynomial_fit")


rule fig6_5_polynomial_fit:
    input:
        **FIG6_5.input,
    output:
        png=report(
            result(layout.FIGURE, figure="fig6_5_polynomial_fit"),
            caption=figure_table.caption("fig6_5_polynomial_fit"),
            category=BY_NAME["fig6_5_polynomial_fit"].category,
        ),
        csv=result(layout.FIGURE_DATA, figure="fig6_5_polynomial_fit"),
        errors=result(layout.FIG6_5_ERRORS),
    log:
        LOGS / "figures" / "fig6_5_polynomial_fit.log",
    benchmark:
        BENCH / "figures" / "fig6_5_polynomial_fit.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=BY_NAME["fig6_5_polynomial_fit"].mem_mb,
        runtime=BY_NAME["fig6_5_polynomial_fit"].runtime,
    params:
        **FIG6_5.params,
    script:
        "../scripts/fig6_5_polynomial_fit.py"


# Every thesis figure the workflow draws that this data root supports, in the table's
# order; the contact sheet puts them in thesis order. What the data root does not support
# is printed once, here.
ALL_THESIS_FIGURES = [
    str(result(layout.FIGURE, figure=name)) for name in figure_table.names("", SYNTHETIC)
]
THESIS_FIGURES = supported(ALL_THESIS_FIGURES)
report_skipped(ALL_THESIS_FIGURES)


rule contact_sheet:
    input:
        THESIS_FIGURES,
    output:
        png=report(
            result(layout.CONTACT_SHEET),
            caption="../report/contact_sheet.rst",
            category="Figures",
        ),
        csv=result(layout.CONTACT_SHEET_DATA),
    log:
        LOGS / "contact_sheet.log",
    benchmark:
        BENCH / "contact_sheet.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=5,
    script:
        "../scripts/contact_sheet.py"


# Every thesis figure and the contact sheet: `snakemake --cores 2 figures`.
rule figures:
    input:
        THESIS_FIGURES,
        rules.contact_sheet.output.png,
