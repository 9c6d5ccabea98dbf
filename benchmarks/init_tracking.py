"""Tracking error from automatic initialisation beside that from the annotation (issue #10).

For every sequence of a dataset of a preset's synthetic data set, places the annotated
frame's landmarks automatically (:func:`fourdface.stages.track.initialise_sequence`,
from the template face: the case of a data root with no annotated frame), tracks the
sequence from them, and compares the error against the truth with that of the workflow's
own tracks (from the generator's simulated manual annotation, whose noise is
``synth.annotator.sequence_pct_iod``). Needs the workflow's cleaned frames and tracks of that
preset::

    snakemake --cores 2 --config preset=tiny -- \\
        runs/synthetic-tiny-seed0/results/eval/tracking_psych_summary.csv
    python benchmarks/init_tracking.py --preset tiny --dataset psych
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pandas as pd

from fourdface import layout
from fourdface.config import load_settings
from fourdface.io.cleaned import CleanedFrames, cleaned_frame_paths
from fourdface.io.landmarks import read_landmark_track
from fourdface.io.manifest import read_manifest
from fourdface.stages.track import initialise_sequence
from fourdface.track.evaluate import summarise, tracking_errors
from fourdface.track.sequence import track_sequence


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="tiny")
    parser.add_argument("--dataset", default="psych")
    args = parser.parse_args()
    settings = load_settings(None, args.preset)
    data, work = settings.data_root, settings.work_dir
    noise = settings.synth["synth"]["annotator"]["sequence_pct_iod"]
    manual = f"annotation (simulated manual, {noise} % IOD)"
    rows = {manual: [], "automatic (template face)": []}
    init_errors = []
    with tempfile.TemporaryDirectory() as tmp:
        for seq in read_manifest(data).select(args.dataset):
            names = {"dataset": seq.dataset, "sequence": seq.sequence}
            clean = layout.CLEAN_QC.path(work, **names)
            truth = read_landmark_track(layout.truth_landmarks(layout.TRUTH.path(data, **names)))[1]
            tracked = read_landmark_track(layout.TRACK.path(work, **names))[1]
            rows[manual].append(tracking_errors(tracked, truth))
            frame = seq.annotated_frame
            points = initialise_sequence(clean, frame, Path(tmp) / "a.csv", Path(tmp) / "r.csv")
            init_errors.append(tracking_errors(points[None], truth[frame][None]))
            tracks = track_sequence(
                CleanedFrames(cleaned_frame_paths(clean)),
                frame,
                points,
                settings.track.search,
            )
            rows["automatic (template face)"].append(tracking_errors(tracks.points, truth))
            print(f"{seq.sequence}: done", flush=True)
    table = {
        name: summarise(pd.concat(parts)).set_index("group")["mean_pct_iod"]
        for name, parts in rows.items()
    }
    table["automatic initialisation alone (annotated frame)"] = summarise(
        pd.concat(init_errors)
    ).set_index("group")["mean_pct_iod"]
    print(f"\nmean error, % IOD, {args.preset} {args.dataset}")
    print(pd.DataFrame(table).T.round(2).to_markdown())


if __name__ == "__main__":
    main()
