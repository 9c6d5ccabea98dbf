"""How well experiment 1's method separates the generator's smile types before any capture.

    python benchmarks/exp1_signal.py [--seeds 0 1 2] [--control] [--preset default]
        [--points 1500] [--cores 2]

For each generator seed, every validated psych smile of the preset is played on its
subject's face and sampled at ``--points`` fixed material points of the face region
(:func:`fourdface.synth.face.surface`): exact correspondences, no capture noise, defects,
cleaning, tracking or registration error, and no texture. The frames are aligned to their
Procrustes mean as the AAM aligns them
(:func:`fourdface.model.procrustes.generalised_procrustes`), a shape PCA keeping the
AAM's energy (``aam.energy``) is built without each target subject, and experiment 1
(:func:`fourdface.experiments.exp1.classify_dataset`, the preset's grid and selection)
classifies the smiles from their b-vectors. ``--control`` switches the planted difference
off (``synth.au6_difference: false``). Prints one Markdown row per seed: mean AUC and
accuracy over the test subjects, and each subject's AUC. About 2-5 minutes per seed.

This is the ceiling the full pipeline (``benchmarks/exp1_validity.py``) can reach: if the
method cannot tell the types apart here, no tracker or registration will help.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd
from sklearn.decomposition import PCA

from fourdface.config import load_config
from fourdface.experiments.exp1 import classify_dataset
from fourdface.model.procrustes import generalised_procrustes
from fourdface.synth import face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.plan import SMILE_TYPES, psych_sequences


def material_points(n: int, seed: int = 0) -> np.ndarray:
    """``(n, 2)`` chart points ``(s, t)`` drawn uniformly over the face region."""
    rng = np.random.default_rng(seed)
    st = rng.uniform(-1.0, 1.0, size=(40 * n, 2))
    return st[face.face_region(st)][:n]


def exact_bvectors(config: dict, st: np.ndarray) -> tuple[pd.DataFrame, dict]:
    """The psych smile table and, per target subject, the b-vectors of every smile.

    Returns
    -------
    tuple
        The smile table (one row per validated psych smile, the whole capture) and
        ``subject -> {("psych", sequence): (frames (n,), B (n, k))}`` from the shape PCA
        built without that subject.
    """
    duchenne = {name: d for name, d, _ in SMILE_TYPES}
    rows, shapes, owner = [], [], []
    for seq, smile_type, validated in psych_sequences(config):
        if not validated:
            continue
        identity = face.identity_for(seq.subject, config["seed"])
        track = expression_track(config, sequence_scenario(config, seq))
        shapes += [face.surface(identity, st, track.at(i)) for i in range(seq.n_frames)]
        owner += [(seq.sequence, seq.subject, i) for i in range(seq.n_frames)]
        rows.append(
            {
                "dataset": "psych",
                "sequence": seq.sequence,
                "subject": seq.subject,
                "smile": seq.sequence,
                "start": 0,
                "stop": seq.n_frames,
                "duchenne": duchenne[smile_type],
                "role": "psych",
                "validated": True,
            }
        )
    stacked = np.asarray(shapes)
    alignment = generalised_procrustes(lambda: iter([stacked]))
    X = np.stack([t.apply(s).ravel() for t, s in zip(alignment.transforms, stacked, strict=True)])
    frames = pd.DataFrame(owner, columns=["sequence", "subject", "frame"])
    bvectors = {}
    for subject in sorted(frames["subject"].unique()):
        train = (frames["subject"] != subject).to_numpy()
        B = PCA(config["aam"]["energy"], svd_solver="full").fit(X[train]).transform(X)
        bvectors[subject] = {
            ("psych", name): (group["frame"].to_numpy(), B[group.index.to_numpy()])
            for name, group in frames.groupby("sequence")
        }
    return pd.DataFrame(rows), bvectors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--control", action="store_true")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--points", type=int, default=1500)
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    st = material_points(args.points)
    print(f"# preset {args.preset}, {args.points} material points, control {args.control}")
    print("| seed | AU6 difference | mean AUC | mean accuracy | AUC per subject | seconds |")
    print("|---|---|---|---|---|---|")
    for seed in args.seeds:
        start = time.perf_counter()
        config = load_config(preset=args.preset, overrides={"seed": seed})
        config["synth"]["au6_difference"] = not args.control
        smiles, bvectors = exact_bvectors(config, st)
        table, _ = classify_dataset(
            "psych",
            smiles,
            bvectors,
            config["exp1"],
            selection=config["exp1"]["selection"],
            n_jobs=args.cores,
        )
        subjects = table[table["subject"] != "mean"]
        print(
            f"| {seed} | {not args.control} | {subjects['auc'].mean():.3f} "
            f"| {subjects['accuracy'].mean():.3f} "
            f"| {' / '.join(f'{a:.2f}' for a in subjects['auc'])} "
            f"| {time.perf_counter() - start:.0f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
