"""How much of the smiles' expression motion the tracks carry, per landmark and smile type.

    python benchmarks/expression_motion.py RUN [--dataset psych] [--preset NAME] \\
        [--tracks DIR] [--sequences NAME ...]

``RUN`` is a finished workflow run on a synthetic preset (its folder holds
``data/synthetic/<preset>`` and ``work/<preset>/track``). Per frame, the head's motion is
taken out of the true and of the tracked landmarks alike: each frame's 28 landmarks are
mapped onto the annotated frame's by their least-squares similarity
(:func:`fourdface.model.procrustes.similarity_to`), and what moves then is the expression.
Per landmark pair and smile type (D / ND for psych, from ``psych/labels.csv``; convo sides
are not split) it prints, in mm, the mean over sequences of the largest true expression
displacement from the annotated frame, the gain of the tracked displacement on the true
one (least-squares slope: 1 follows the motion fully, 0 not at all), the mean error of
the tracked displacement and r^2 = 1 - SSE / SS(true displacement) (0: no better than
predicting no motion; a tracker that does not move scores a small error where the motion
is small, but not a positive r^2). The planted Duchenne difference (AU6, the cheek raiser) shows in
the lower lids; where their error exceeds the difference between the types, no model built
on the tracks can see it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fourdface.experiments.smiles import psych_smiles
from fourdface.io.labels import read_labels
from fourdface.io.landmarks import LANDMARK_NAMES, read_landmark_track
from fourdface.io.manifest import read_manifest
from fourdface.model.procrustes import similarity_to

PAIRS = {
    "lower lids": ("eye_l_lower", "eye_r_lower"),
    "upper lids": ("eye_l_upper", "eye_r_upper"),
    "outer eye corners": ("eye_l_outer", "eye_r_outer"),
    "lip corners": ("lip_corner_l", "lip_corner_r"),
    "inner lower lip": ("lip_inner_lower_l", "lip_inner_lower_r"),
}


def expression_displacement(points: np.ndarray, annotated: int) -> np.ndarray:
    """``(F, 28, 3)`` displacement from the annotated frame once each frame's similarity
    onto the annotated frame is applied, mm."""
    reference = points[annotated]
    return np.stack([similarity_to(p, reference).apply(p) for p in points]) - reference


def motion_stats(true: np.ndarray, got: np.ndarray) -> tuple[float, float, float, float]:
    """Of ``(F, k, 3)`` true and tracked expression displacements (mm): the largest true
    displacement, the gain (least-squares slope of the tracked on the true), the mean
    error and r^2 = 1 - SSE / SS(true)."""
    energy = max(float((true * true).sum()), 1e-12)
    return (
        float(np.linalg.norm(true, axis=2).max()),
        float((got * true).sum()) / energy,
        float(np.linalg.norm(got - true, axis=2).mean()),
        1.0 - float(((got - true) ** 2).sum()) / energy,
    )


def motion_table(rows: dict[tuple[str, str], list[tuple[float, float, float, float]]]) -> str:
    """The Markdown table of :func:`motion_stats` rows per (landmarks, smiles), averaged
    over the sequences."""
    lines = [
        "| landmarks | smiles | sequences | largest true displacement, mm | gain | error, mm "
        "| r^2 |",
        "|---|---|---|---|---|---|---|",
    ]
    for (group, kind), values in sorted(rows.items()):
        peak, gain, error, r2 = np.mean(values, axis=0)
        lines.append(
            f"| {group} | {kind} | {len(values)} | {peak:.2f} | {gain:.2f} | {error:.2f} "
            f"| {r2:.2f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--dataset", default="psych")
    parser.add_argument("--preset", help="the run's preset (default: its only data set)")
    parser.add_argument("--tracks", type=Path, help="folder of the tracks (default: the run's)")
    parser.add_argument("--sequences", nargs="*", help="only these sequences")
    args = parser.parse_args()
    presets = sorted(p.name for p in (args.run / "data" / "synthetic").iterdir() if p.is_dir())
    if args.preset is None and len(presets) != 1:
        parser.error(f"{args.run} holds data sets {presets}: say which with --preset")
    data = args.run / "data" / "synthetic" / (args.preset or presets[0])
    manifest = read_manifest(data)
    track_dir = args.tracks or args.run / "work" / data.name / "track" / args.dataset
    if args.dataset == "psych":
        labels = psych_smiles(
            read_labels(data / "psych" / "labels.csv"), manifest, validated_only=False
        )
        kind_of = dict(
            zip(labels["sequence"], labels["duchenne"].map({True: "D", False: "ND"}), strict=True)
        )
    else:
        kind_of = {}
    rows: dict[tuple[str, str], list[tuple[float, float, float, float]]] = {}
    for seq in manifest.select(args.dataset):
        if args.sequences and seq.sequence not in args.sequences:
            continue
        track = track_dir / f"{seq.sequence}.csv"
        frames, tracked, _ = read_landmark_track(track)
        truth_file = data / "truth" / args.dataset / seq.sequence / "landmarks.csv"
        true_frames, truth, _ = read_landmark_track(truth_file)
        if not np.array_equal(frames, true_frames):
            raise SystemExit(f"{track}: its frames are not those of {truth_file}")
        annotated, kind = seq.annotated_frame, kind_of.get(seq.sequence, "all")
        moved = expression_displacement(truth, annotated)
        followed = expression_displacement(tracked, annotated)
        for pair, names in PAIRS.items():
            idx = [LANDMARK_NAMES.index(n) for n in names]
            rows.setdefault((pair, kind), []).append(motion_stats(moved[:, idx], followed[:, idx]))
    print(f"{args.run} ({data.name}, {args.dataset}): expression motion from the annotated frame")
    print()
    print(motion_table(rows))


if __name__ == "__main__":
    main()
