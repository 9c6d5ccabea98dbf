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
