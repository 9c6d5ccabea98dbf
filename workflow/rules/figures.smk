# Figures a person looks at; each is named after the thesis figure it mirrors and has the
# CSV of its data beside it. `snakemake --cores 2 figures` draws every one (not part of the
# default target) and the contact sheet of them all; docs/figures.md lists them.

if SYNTHETIC:

    rule fig3_12_synthetic_smiles:
        input:
            unpack(synthetic_smile_inputs),
        output:
            png=report(
                RESULTS / "figures" / "fig3_12_synthetic_smiles.png",
                caption="../report/fig3_12_synthetic_smiles.rst",
                category="Synthetic data",
            ),
            csv=RESULTS / "figures" / "fig3_12_synthetic_smiles.csv",
        log:
            LOGS / "fig3_12_synthetic_smiles.log",
        benchmark:
            BENCH / "fig3_12_synthetic_smiles.tsv"
        conda:
            CONDA_ENV
        threads: 1
        resources:
            mem_mb=1000,
            runtime=5,
        params:
            data_root=DATA,
            subject=MANIFEST.subjects[0],
        script:
            "../scripts/fig3_12_synthetic_smiles.py"


rule fig4_20_unified_texture_map:
    input:
        unpack(utm_figure_inputs),
    output:
        png=report(
            RESULTS / "figures" / "fig4_20_unified_texture_map.png",
            caption="../report/fig4_20_unified_texture_map.rst",
            category="Pre-processing",
        ),
        csv=RESULTS / "figures" / "fig4_20_unified_texture_map.csv",
    log:
        LOGS / "fig4_20_unified_texture_map.log",
    benchmark:
        BENCH / "fig4_20_unified_texture_map.tsv"
    conda:
        CONDA_ENV
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    params:
        data_root=DATA,
        sequence=MANIFEST.sequences[0],
        mm_per_unit=MANIFEST.mm_per_unit,
    script:
        "../scripts/fig4_20_unified_texture_map.py"


# Every thesis figure the workflow draws that this data root supports, in the order of
# the chapter lists (included before this file); the contact sheet puts them in thesis
# order. What the data root does not support is printed once, here.
ALL_THESIS_FIGURES = list(
    dict.fromkeys(
        str(p)
        for p in [
            *([RESULTS / "figures" / "fig3_12_synthetic_smiles.png"] if SYNTHETIC else []),
            RESULTS / "figures" / "fig4_20_unified_texture_map.png",
            *FIGURES_CH4,
            *FIGURES_CH5,
            *FIGURES_CH6,
            *FIGURES_CH7,
        ]
    )
)
THESIS_FIGURES = supported(ALL_THESIS_FIGURES)
report_skipped(ALL_THESIS_FIGURES)


rule contact_sheet:
    input:
        THESIS_FIGURES,
    output:
        png=report(
            RESULTS / "figures" / "contact_sheet.png",
            caption="../report/contact_sheet.rst",
            category="Figures",
        ),
        csv=RESULTS / "figures" / "contact_sheet.csv",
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
