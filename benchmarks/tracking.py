"""Landmark tracking against ground truth and the optical-flow baseline (issue #5, "Measure").

Generates synthetic sequences (fixed seed) into a temporary folder, cleans them with the
pipeline's own pre-processing, and tracks them on one core:

* a smile at **thesis size** (``--vertices 30000``, 60 fps, 2048² atlas, 1024² UTM):
  ``--frames`` frames from the onset, tracked forwards and backwards from the middle
  frame with the exact annotation (the tracker's own error) and with the simulated
  annotator noise (3.52 % IOD); texture only and texture + curvature; the optical-flow
  baseline on the same frames;
* a **conversation capture** at the ``default`` preset's resolution and frame rate (3000
  vertices, 10 fps), ``--convo-frames`` frames, for drift (the slope of the error over
  time) beside the baseline's.

Errors are % of the true inter-ocular distance per landmark group (mean, p95). Speed is
frames per second of CPU time (``time.process_time``, which a loaded machine inflates
less than wall time) of tracking alone (frames read beforehand; reading a thesis-size OBJ
with its UTM is timed apart; the optical-flow figure includes reading and rendering).
Run from the repository root::

    python benchmarks/tracking.py --frames 30 --convo-frames 150
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from fourdface.config import TrackSettings, load_config, synth_config  # noqa: E402
from fourdface.errors import FourDFaceError  # noqa: E402
from fourdface.io.cleaned import CleanedFrames, read_frame_surface  # noqa: E402
from fourdface.io.landmarks import inter_ocular_distance  # noqa: E402
from fourdface.preprocess import CleanParams, UtmParams  # noqa: E402
from fourdface.stages.clean import preprocess_frame  # noqa: E402
from fourdface.stages.synth import synth_frame  # noqa: E402
from fourdface.synth import face  # noqa: E402
from fourdface.synth.generate import expression_track, sequence_scenario  # noqa: E402
from fourdface.synth.identity import identity_for  # noqa: E402
from fourdface.synth.plan import plan_manifest  # noqa: E402
from fourdface.track.evaluate import drift_per_s, summarise, tracking_errors  # noqa: E402
from fourdface.track.flow import track_sequence_flow  # noqa: E402
from fourdface.track.sequence import track_sequence  # noqa: E402


def make_sequence(
    config: dict, dataset: str, name: str, start: int, n: int, folder: Path
) -> tuple[list[Path], np.ndarray, int]:
    """Generate and clean ``n`` frames from ``start``; a frame that fails cleaning is
    replaced by the previous one (thesis 4.7). Returns paths, truth, failures."""
    seq = plan_manifest(synth_config(config)).get(dataset, name)
    identity = identity_for(seq.subject, config["seed"])
    expression = expression_track(
        synth_config(config), sequence_scenario(synth_config(config), seq)
    )
    raw, clean = folder / "raw", folder / "clean"
    raw.mkdir(parents=True)
    clean.mkdir()
    paths, truth, failed = [], [], 0
    for k in range(n):
        synth_frame(synth_config(config), seq, identity, expression.at(start + k), k, raw, raw)
        out = clean / f"frame_{k:05d}.obj"
        try:
            preprocess_frame(
                raw / out.name,
                out,
                clean=CleanParams.from_mapping(config["clean"]),
                utm=UtmParams.from_mapping(config["utm"]),
            )
            paths.append(out)
        except FourDFaceError:
            failed += 1
            paths.append(paths[-1] if paths else None)
        truth.append(face.landmarks(identity, expression.at(start + k)))
        (raw / out.name).unlink()
    if paths[0] is None:
        paths[0] = next(p for p in paths if p is not None)
    paths = [p if p is not None else paths[0] for p in paths]
    return paths, np.array(truth), failed


def noisy(points: np.ndarray, pct_iod: float, seed: int) -> np.ndarray:
    """The annotation with the generator's annotator noise: mean offset ``pct_iod``."""
    rng = np.random.default_rng(seed)
    step = rng.normal(size=points.shape)
    step /= np.linalg.norm(step, axis=1, keepdims=True)
    return points + step * pct_iod / 100 * float(inter_ocular_distance(points))


def report(name: str, errors: pd.DataFrame, fps: float | None) -> dict:
    s = summarise(errors).set_index("group")
    row = {"run": name}
    for g in s.index:
        row[f"{g} mean"] = round(s.loc[g, "mean_pct_iod"], 2)
    row["all p95"] = round(s.loc["all", "p95_pct_iod"], 2)
    row["fps"] = None if fps is None else round(fps, 2)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=30)
    parser.add_argument("--vertices", type=int, default=30000)
    parser.add_argument("--convo-frames", type=int, default=150)
    args = parser.parse_args()
    thesis = load_config(None, "thesis", {"synth": {"vertices": args.vertices}})
    default = load_config(None, "default")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        seq = plan_manifest(synth_config(thesis)).get("psych", "A_D_closed_01")
        t0 = time.perf_counter()
        paths, truth, failed = make_sequence(
            thesis, "psych", seq.sequence, seq.n_frames // 6, args.frames, Path(tmp) / "smile"
        )
        print(
            f"smile: {args.frames} frames generated and cleaned in "
            f"{time.perf_counter() - t0:.0f} s, {failed} failed (replaced)"
        )
        t0 = time.perf_counter()
        frames = [read_frame_surface(p) for p in paths]
        read_s = (time.perf_counter() - t0) / len(frames)
        faces = np.mean([len(f.faces) for f in frames])
        mid = args.frames // 2
        noise = thesis["synth"]["annotator"]["sequence_pct_iod"]
        for features in (["texture"], ["texture", "curvature"]):
            params = TrackSettings.from_mapping(dict(thesis["track"], features=features)).search
            for label, init in (
                ("exact", truth[mid]),
                (f"noise {noise} %", noisy(truth[mid], noise, 1)),
            ):
                cpu = time.process_time()
                tracks = track_sequence(frames, mid, init, params)
                cpu = time.process_time() - cpu
                rows.append(
                    report(
                        f"thesis-size {'+'.join(features)}, {label} init",
                        tracking_errors(tracks.points, truth),
                        tracks.n_frames / cpu,
                    )
                )
        cpu = time.process_time()
        flow = track_sequence_flow(CleanedFrames(paths), mid, truth[mid])
        cpu = time.process_time() - cpu
        rows.append(
            report(
                "thesis-size optical flow (incl. reading + rendering)",
                tracking_errors(flow.points, truth),
                flow.n_frames / cpu,
            )
        )
        rows.append(
            {
                "run": "no tracking (annotated frame's points)",
                **{
                    k: v
                    for k, v in report(
                        "", tracking_errors(np.repeat(truth[mid][None], len(truth), 0), truth), None
                    ).items()
                    if k != "run"
                },
            }
        )
        convo = plan_manifest(synth_config(default)).select("convo")[0]
        paths, truth, failed = make_sequence(
            default, "convo", convo.sequence, 0, args.convo_frames, Path(tmp) / "convo"
        )
        mid = args.convo_frames // 2
        cpu = time.process_time()
        tracks = track_sequence(
            CleanedFrames(paths),
            mid,
            truth[mid],
            TrackSettings.from_mapping(default["track"]).search,
        )
        cpu = time.process_time() - cpu
        e = tracking_errors(tracks.points, truth)
        flow_e = tracking_errors(
            track_sequence_flow(CleanedFrames(paths), mid, truth[mid]).points, truth
        )
        fps = default["synth"]["fps"]
        rows.append(
            {
                **report(
                    f"default-size convo {args.convo_frames} frames, tracker (incl. reading)",
                    e,
                    tracks.n_frames / cpu,
                ),
                "drift %IOD/s": round(drift_per_s(e[e.frame >= mid], fps), 3),
            }
        )
        rows.append(
            {
                **report("default-size convo, optical flow", flow_e, None),
                "drift %IOD/s": round(drift_per_s(flow_e[flow_e.frame >= mid], fps), 3),
            }
        )
    print(f"thesis-size frames: {faces:.0f} faces; reading one cleaned frame + UTM: {read_s:.2f} s")
    print(pd.DataFrame(rows).to_markdown(index=False))


if __name__ == "__main__":
    main()
