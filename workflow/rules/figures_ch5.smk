# Thesis figures of chapter 5 drawn from the workflow's outputs (issue #24); each
# results/figures/figC_N_<slug>.png has its data as CSV beside it and a report caption.
# What each rule reads is planned from the manifest by fourdface.stages.figures_ch5.
# rule_inputs; every rule runs workflow/scripts/thesis_figure.py, which calls the function of
# that module params.figure names. Figs. 5.17 (track.smk) and 5.21 (register.smk) have
# their own rules.

from fourdface.stages.figures_ch5 import rule_inputs as ch5_rule_inputs

# planned on the data sets used (USED), from the mask subject's sequences (where it has
# none there, the figures are skipped: their rules are planned on the whole manifest)
CH5 = ch5_rule_inputs(
    USED if SUPPORT.supports("fig5_3_tracked_frames") else MANIFEST,
    WORK,
    CHUNK,
    SUPPORT.mask_subject,
    annotation_file,
)


rule fig5_3_tracked_frames:
    input:
        **CH5["fig5_3_tracked_frames"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_3_tracked_frames.png",
            caption="../report/fig5_3_tracked_frames.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_3_tracked_frames.csv",
    log:
        LOGS / "figures" / "fig5_3_tracked_frames.log",
    benchmark:
        BENCH / "figures" / "fig5_3_tracked_frames.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_3_tracked_frames"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_7_triangulated_uv:
    input:
        **CH5["fig5_7_triangulated_uv"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_7_triangulated_uv.png",
            caption="../report/fig5_7_triangulated_uv.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_7_triangulated_uv.csv",
    log:
        LOGS / "figures" / "fig5_7_triangulated_uv.log",
    benchmark:
        BENCH / "figures" / "fig5_7_triangulated_uv.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_7_triangulated_uv"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_8_tracked_mesh:
    input:
        **CH5["fig5_8_tracked_mesh"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_8_tracked_mesh.png",
            caption="../report/fig5_8_tracked_mesh.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_8_tracked_mesh.csv",
    log:
        LOGS / "figures" / "fig5_8_tracked_mesh.log",
    benchmark:
        BENCH / "figures" / "fig5_8_tracked_mesh.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_8_tracked_mesh"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_14_n_ring_neighbourhood:
    input:
        **CH5["fig5_14_n_ring_neighbourhood"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_14_n_ring_neighbourhood.png",
            caption="../report/fig5_14_n_ring_neighbourhood.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_14_n_ring_neighbourhood.csv",
    log:
        LOGS / "figures" / "fig5_14_n_ring_neighbourhood.log",
    benchmark:
        BENCH / "figures" / "fig5_14_n_ring_neighbourhood.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_14_n_ring_neighbourhood"]["params"],
        track=CFG["track"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_15_descriptor:
    input:
        **CH5["fig5_15_descriptor"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_15_descriptor.png",
            caption="../report/fig5_15_descriptor.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_15_descriptor.csv",
    log:
        LOGS / "figures" / "fig5_15_descriptor.log",
    benchmark:
        BENCH / "figures" / "fig5_15_descriptor.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_15_descriptor"]["params"],
        track=CFG["track"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_16_local_search:
    input:
        **CH5["fig5_16_local_search"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_16_local_search.png",
            caption="../report/fig5_16_local_search.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_16_local_search.csv",
    log:
        LOGS / "figures" / "fig5_16_local_search.log",
    benchmark:
        BENCH / "figures" / "fig5_16_local_search.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_16_local_search"]["params"],
        track=CFG["track"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_18_annotated_registered:
    input:
        **CH5["fig5_18_annotated_registered"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_18_annotated_registered.png",
            caption="../report/fig5_18_annotated_registered.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_18_annotated_registered.csv",
    log:
        LOGS / "figures" / "fig5_18_annotated_registered.log",
    benchmark:
        BENCH / "figures" / "fig5_18_annotated_registered.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_18_annotated_registered"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_19_textured_wireframe:
    input:
        **CH5["fig5_19_textured_wireframe"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_19_textured_wireframe.png",
            caption="../report/fig5_19_textured_wireframe.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_19_textured_wireframe.csv",
    log:
        LOGS / "figures" / "fig5_19_textured_wireframe.log",
    benchmark:
        BENCH / "figures" / "fig5_19_textured_wireframe.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_19_textured_wireframe"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_20_snapping_cases:
    input:
        **CH5["fig5_20_snapping_cases"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_20_snapping_cases.png",
            caption="../report/fig5_20_snapping_cases.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_20_snapping_cases.csv",
    log:
        LOGS / "figures" / "fig5_20_snapping_cases.log",
    benchmark:
        BENCH / "figures" / "fig5_20_snapping_cases.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_20_snapping_cases"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_22_reference_subject:
    input:
        **CH5["fig5_22_reference_subject"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_22_reference_subject.png",
            caption="../report/fig5_22_reference_subject.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_22_reference_subject.csv",
    log:
        LOGS / "figures" / "fig5_22_reference_subject.log",
    benchmark:
        BENCH / "figures" / "fig5_22_reference_subject.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_22_reference_subject"]["params"],
    script:
        "../scripts/thesis_figure.py"


rule fig5_23_other_subject:
    input:
        **CH5["fig5_23_other_subject"]["input"],
    output:
        png=report(
            RESULTS / "figures" / "fig5_23_other_subject.png",
            caption="../report/fig5_23_other_subject.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig5_23_other_subject.csv",
    log:
        LOGS / "figures" / "fig5_23_other_subject.log",
    benchmark:
        BENCH / "figures" / "fig5_23_other_subject.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        **CH5["fig5_23_other_subject"]["params"],
    script:
        "../scripts/thesis_figure.py"


# Every chapter 5 figure (the `figures` target, rules/figures.smk); Fig. 5.17 needs the
# synthetic truth (its tracking error).
FIGURES_CH5 = [
    RESULTS / "figures" / f"{name}.png"
    for name in [
        "fig5_3_tracked_frames",
        "fig5_7_triangulated_uv",
        "fig5_8_tracked_mesh",
        "fig5_14_n_ring_neighbourhood",
        "fig5_15_descriptor",
        "fig5_16_local_search",
        "fig5_17_tracked_smile",
        "fig5_18_annotated_registered",
        "fig5_19_textured_wireframe",
        "fig5_20_snapping_cases",
        "fig5_21_registered_frames",
        "fig5_22_reference_subject",
        "fig5_23_other_subject",
    ]
    if SYNTHETIC or name != "fig5_17_tracked_smile"
]
