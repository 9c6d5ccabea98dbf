# Figures a person looks at; each is named after the thesis figure it mirrors and has the
# CSV of its data beside it.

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
    script:
        "../scripts/fig4_20_unified_texture_map.py"
