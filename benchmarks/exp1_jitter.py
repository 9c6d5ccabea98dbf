"""Experiment 1's sensitivity to rounding-sized changes of its b-vectors (issue #8).

    python benchmarks/exp1_jitter.py WORK [--repeats 5] [--scale 1e-6] [--cores 2]

``WORK`` is a workflow run's ``work/<preset>`` folder with ``model/psych/smiles.csv`` and
``model/psych/bvectors_without_<subject>.csv``; the run's ``config/config.yaml`` (two
folders up) gives the grid and the selection. Repeat 0 classifies the psych smiles from
those b-vectors as they are (the workflow's result); every further repeat first adds to
each b-vector value seeded Gaussian noise of ``--scale`` times its column's standard
deviation (1e-6 is the size of the float32 rounding of the AAM's streamed PCAs) and
classifies again with the same grid and nested selection. Prints one Markdown row per
repeat: mean AUC and accuracy over the test subjects, and each subject's AUC and chosen
degree / PCs. The spread of the rows is the part of experiment 1's result that the
selection's near-ties, not the smiles, decide.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from exp1_psych import load_run, psych_subjects, score_cells


def jittered(table: dict, scale: float, rng: np.random.Generator) -> dict:
    """``table`` (``key -> (frames, B)``) with noise of ``scale`` x each column's SD."""
    sd = np.concatenate([b for _, b in table.values()]).std(axis=0)
    return {k: (f, b + rng.normal(size=b.shape) * scale * sd) for k, (f, b) in table.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("work", type=Path)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scale", type=float, default=1e-6)
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    config, smiles, tables = load_run(args.work)
    print(f"# {args.work}, noise {args.scale:g} x column SD")
    print("| repeat | mean AUC | mean accuracy | AUC per subject | degree / PCs per subject |")
    print("|---|---|---|---|---|")
    for repeat in range(args.repeats + 1):
        rng = np.random.default_rng(repeat)
        bvectors = (
            tables if repeat == 0 else {s: jittered(t, args.scale, rng) for s, t in tables.items()}
        )
        rows = psych_subjects(smiles, bvectors, config, args.cores)
        chosen = zip(rows["degree"], rows["n_pcs"], strict=True)
        print(
            f"| {repeat} | {score_cells(rows)} | {' / '.join(f'{d}, {k}' for d, k in chosen)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
