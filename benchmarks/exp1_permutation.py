"""Experiment 1's chance level on a run's own b-vectors: a label-permutation test (issue #8).

    python benchmarks/exp1_permutation.py WORK [--permutations 30] [--first 1] [--cores 2]

``WORK`` is a workflow run's ``work/<preset>`` folder, as for ``exp1_jitter.py``; the
run's ``config/config.yaml`` (two folders up) gives the grid and the selection.
Permutation 0 classifies the psych smiles as they are (the workflow's result). Every
further permutation shuffles the Duchenne labels within each subject (seeded by its
number), so that each subject keeps its count of D and ND smiles and every fold its class
balance, and reruns experiment 1 on the same b-vectors with the same grid and nested
selection. Without a difference between the smile types their labels are exchangeable
within a subject, so the permuted mean AUCs are the experiment's null distribution on
these very features: what "chance" is for this data and this selection. Prints one
Markdown row per permutation, then the null's mean, SD and 95th percentile and the
one-sided p-value of the observed mean AUC, (1 + #{null >= observed}) / (1 + N).

Permutation ``k``'s shuffle depends on ``k`` alone, so a null can be built in parts:
``--first 31 --permutations 100`` runs permutations 31-100 (and 0), which with an earlier
run of 1-30 on the same b-vectors make the null of 1-100; count the p-value over the
rows of both.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from exp1_psych import load_run, psych_subjects, score_cells


def permuted(smiles: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """``smiles`` with its ``duchenne`` labels shuffled within each subject."""
    out = smiles.copy()
    for _, rows in out.groupby("subject").groups.items():
        out.loc[rows, "duchenne"] = rng.permutation(out.loc[rows, "duchenne"].to_numpy())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("work", type=Path)
    parser.add_argument("--permutations", type=int, default=30)
    parser.add_argument("--first", type=int, default=1)
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    config, smiles, bvectors = load_run(args.work)
    print(f"# {args.work}, permutations {args.first}-{args.permutations} within subjects")
    print("| permutation | mean AUC | mean accuracy | AUC per subject |")
    print("|---|---|---|---|")
    aucs = []
    for k in [0, *range(max(args.first, 1), args.permutations + 1)]:
        labelled = smiles if k == 0 else permuted(smiles, np.random.default_rng(k))
        rows = psych_subjects(labelled, bvectors, config, args.cores)
        aucs.append(float(rows["auc"].mean()))
        print(f"| {k} | {score_cells(rows)} |", flush=True)
    observed, null = aucs[0], np.array(aucs[1:])
    if len(null):
        p = (1 + int((null >= observed).sum())) / (1 + len(null))
        print(
            f"\nobserved mean AUC {observed:.3f}; null mean {null.mean():.3f}, "
            f"SD {null.std(ddof=1) if len(null) > 1 else 0.0:.3f}, "
            f"95th percentile {np.percentile(null, 95):.3f}; one-sided p = {p:.3f}"
        )


if __name__ == "__main__":
    main()
