# Thesis figures of chapter 4 drawn from the workflow's outputs (issue #24); each
# results/figures/figC_N_<slug>.png has its data as CSV beside it and a report caption.
# Every rule runs workflow/scripts/thesis_figure.py, which calls the entry point of
# fourdface.stages.figures_ch4 that params.figure names on the first sequence's raw
# frames, its first chunk of cleaned frames and its cleaning QC. Fig. 4.20 has its rule in
# figures.smk. Raw frames are read in the data root's units times params.mm_per_unit (the
# manifest's), so their positions are the cleaned frames' mm.


CH4_SEQUENCE = MANIFEST.sequences[0]
CH4_RAW = {"raw": DATA / CH4_SEQUENCE.path}
CH4_CLEANED = {
    "chunk": work(layout.CLEAN_CHUNK, **of(CH4_SEQUENCE), chunk="0000"),
    "qc": work(layout.CLEAN_QC, **of(CH4_SEQUENCE)),
}
CH4_FRAME = {**CH4_RAW, **CH4_CLEANED}
"""The inputs of the figures: the first sequence's raw frame folder, its first chunk of
cleaned frames and its cleaning QC."""

FIGURES_CH4 = [
    RESULTS / "figures" / "fig4_2_texture_seams.png",
    RESULTS / "figures" / "fig4_5_atlas_layouts.png",
    RESULTS / "figures" / "fig4_6_duplicate_vertices.png",
    RESULTS / "figures" / "fig4_7_atlas_and_utm.png",
    RESULTS / "figures" / "fig4_10_non_manifold_edge.png",
    RESULTS / "figures" / "fig4_11_non_manifold_vertex.png",
    RESULTS / "figures" / "fig4_14_regular_holes.png",
    RESULTS / "figures" / "fig4_15_holes_with_faces.png",
    RESULTS / "figures" / "fig4_16_pinched_holes.png",
    RESULTS / "figures" / "fig4_19_scaled_uv.png",
    RESULTS / "figures" / "fig4_25_flattening_failure.png",
]


rule fig4_2_texture_seams:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_2_texture_seams.png",
            caption="../report/fig4_2_texture_seams.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_2_texture_seams.csv",
    log:
        LOGS / "figures" / "fig4_2_texture_seams.log",
    benchmark:
        BENCH / "figures" / "fig4_2_texture_seams.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_2_texture_seams",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_5_atlas_layouts:
    input:
        **CH4_RAW,
    output:
        png=report(
            RESULTS / "figures" / "fig4_5_atlas_layouts.png",
            caption="../report/fig4_5_atlas_layouts.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_5_atlas_layouts.csv",
    log:
        LOGS / "figures" / "fig4_5_atlas_layouts.log",
    benchmark:
        BENCH / "figures" / "fig4_5_atlas_layouts.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_5_atlas_layouts",
    script:
        "../scripts/thesis_figure.py"


rule fig4_6_duplicate_vertices:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_6_duplicate_vertices.png",
            caption="../report/fig4_6_duplicate_vertices.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_6_duplicate_vertices.csv",
    log:
        LOGS / "figures" / "fig4_6_duplicate_vertices.log",
    benchmark:
        BENCH / "figures" / "fig4_6_duplicate_vertices.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_6_duplicate_vertices",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_7_atlas_and_utm:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_7_atlas_and_utm.png",
            caption="../report/fig4_7_atlas_and_utm.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_7_atlas_and_utm.csv",
    log:
        LOGS / "figures" / "fig4_7_atlas_and_utm.log",
    benchmark:
        BENCH / "figures" / "fig4_7_atlas_and_utm.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_7_atlas_and_utm",
    script:
        "../scripts/thesis_figure.py"


rule fig4_10_non_manifold_edge:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_10_non_manifold_edge.png",
            caption="../report/fig4_10_non_manifold_edge.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_10_non_manifold_edge.csv",
    log:
        LOGS / "figures" / "fig4_10_non_manifold_edge.log",
    benchmark:
        BENCH / "figures" / "fig4_10_non_manifold_edge.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_10_non_manifold_edge",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_11_non_manifold_vertex:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_11_non_manifold_vertex.png",
            caption="../report/fig4_11_non_manifold_vertex.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_11_non_manifold_vertex.csv",
    log:
        LOGS / "figures" / "fig4_11_non_manifold_vertex.log",
    benchmark:
        BENCH / "figures" / "fig4_11_non_manifold_vertex.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_11_non_manifold_vertex",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_14_regular_holes:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_14_regular_holes.png",
            caption="../report/fig4_14_regular_holes.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_14_regular_holes.csv",
    log:
        LOGS / "figures" / "fig4_14_regular_holes.log",
    benchmark:
        BENCH / "figures" / "fig4_14_regular_holes.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_14_regular_holes",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_15_holes_with_faces:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_15_holes_with_faces.png",
            caption="../report/fig4_15_holes_with_faces.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_15_holes_with_faces.csv",
    log:
        LOGS / "figures" / "fig4_15_holes_with_faces.log",
    benchmark:
        BENCH / "figures" / "fig4_15_holes_with_faces.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_15_holes_with_faces",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_16_pinched_holes:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_16_pinched_holes.png",
            caption="../report/fig4_16_pinched_holes.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_16_pinched_holes.csv",
    log:
        LOGS / "figures" / "fig4_16_pinched_holes.log",
    benchmark:
        BENCH / "figures" / "fig4_16_pinched_holes.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_16_pinched_holes",
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/thesis_figure.py"


rule fig4_19_scaled_uv:
    input:
        **CH4_FRAME,
    output:
        png=report(
            RESULTS / "figures" / "fig4_19_scaled_uv.png",
            caption="../report/fig4_19_scaled_uv.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_19_scaled_uv.csv",
    log:
        LOGS / "figures" / "fig4_19_scaled_uv.log",
    benchmark:
        BENCH / "figures" / "fig4_19_scaled_uv.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_19_scaled_uv",
        mm_per_unit=MANIFEST.mm_per_unit,
        clean=CFG["clean"],
    script:
        "../scripts/thesis_figure.py"


rule fig4_25_flattening_failure:
    input:
        **CH4_CLEANED,
    output:
        png=report(
            RESULTS / "figures" / "fig4_25_flattening_failure.png",
            caption="../report/fig4_25_flattening_failure.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "fig4_25_flattening_failure.csv",
    log:
        LOGS / "figures" / "fig4_25_flattening_failure.log",
    benchmark:
        BENCH / "figures" / "fig4_25_flattening_failure.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="fig4_25_flattening_failure",
    script:
        "../scripts/thesis_figure.py"
