"""Automatic landmark initialisation and the annotation tool's render latency (issue #10).

::

    python benchmarks/landmark_init.py [--preset thesis] [--pairs 3] [--seed 0] [--cache DIR]
        [--session-views 14] [--seconds-per-click 3.0]

Generates synthetic raw frames of four subjects (the first psych sequence of each; frame 0
of subject A, the middle frame of the others) at the preset's size with
``fourdface.synth``, cleans them with ``fourdface.stages.clean.preprocess_frame`` (as the
workflow does) and runs :func:`fourdface.landmarks.initialise_landmarks` on each target
(the other subjects) from two references: subject A's frame with its true landmarks, and
the synthetic template face used when nothing is annotated
(:func:`fourdface.landmarks.init.template_reference`). Prints, per target and as a mean,
the error against the generator's true landmarks in % of the inter-ocular distance per
landmark group (beside the thesis's repeated-annotation error, 3.52 %) and the seconds per
frame (wall and CPU, with the load average: the machine is shared). Then it times the
annotation tool's server-side render of a view change (moderngl on the shared EGL context,
JPEG encoding, 28 markers) and its face-id pick at that size, and runs a scripted session
(28 clicks and ``--session-views`` view changes) for an estimate of the annotation time
per frame.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

THESIS_REPEATED_ANNOTATION_PCT_IOD = 3.52
"""The thesis's error between repeated manual annotations, % IOD (5.7.1)."""


def synthetic_frame(
    config: dict, dataset: str, sequence: str, k: int, out: Path
) -> tuple[Path, np.ndarray]:
    """Write raw frame ``k`` of a synthetic sequence and clean it.

    Returns
    -------
    Path, numpy.ndarray
        The cleaned OBJ and the frame's true landmarks ``(28, 3)`` mm.
    """
    from fourdface.config import synth_config
    from fourdface.preprocess import CleanParams, UtmParams
    from fourdface.stages.clean import preprocess_frame
    from fourdface.stages.synth import synth_frame
    from fourdface.synth import face
    from fourdface.synth.generate import expression_track, planned_sequence, sequence_scenario
    from fourdface.synth.identity import identity_for

    seq = planned_sequence(synth_config(config), dataset, sequence)
    identity = identity_for(seq.subject, config["seed"])
    expression = expression_track(
        synth_config(config), sequence_scenario(synth_config(config), seq)
    ).at(k)
    truth = face.landmarks(identity, expression)
    raw_dir, clean_dir = out / "raw" / sequence, out / "clean" / sequence
    cleaned = clean_dir / f"frame_{k:05d}.obj"
    if not cleaned.is_file():
        raw_dir.mkdir(parents=True, exist_ok=True)
        clean_dir.mkdir(parents=True, exist_ok=True)
        synth_frame(synth_config(config), seq, identity, expression, k, raw_dir, raw_dir)
        preprocess_frame(
            raw_dir / f"frame_{k:05d}.obj",
            cleaned,
            clean=CleanParams.from_mapping(config["clean"]),
            utm=UtmParams.from_mapping(config["utm"]),
        )
    return cleaned, truth


def _pairs(config: dict, count: int) -> list[tuple[str, int]]:
    """(psych sequence, frame) per subject: the first sequence, its middle frame."""
    from fourdface.config import synth_config
    from fourdface.synth.plan import plan_manifest

    manifest = plan_manifest(synth_config(config))
    chosen: dict[str, tuple[str, int]] = {}
    for seq in manifest.select("psych"):
        if seq.subject not in chosen:
            chosen[seq.subject] = (seq.sequence, seq.n_frames // 2)
    frames = [(name, 0) if i == 0 else (name, k) for i, (name, k) in enumerate(chosen.values())]
    return frames[: count + 1]


def _error_table(described, ref_v, ref_f, ref_lm, targets, config) -> None:
    """Print the error per group and the time per frame of one reference's targets."""
    from fourdface.io.landmarks import landmark_groups
    from fourdface.landmarks import initialise_landmarks, landmark_errors_pct_iod

    groups = [*landmark_groups(), "all"]
    print(f"\nreference: {described}; load average before: {os.getloadavg()[0]:.2f}\n")
    print("| target | " + " | ".join(groups) + " | s/frame | rigid rms mm | scale |")
    print("|---" * (len(groups) + 4) + "|")
    rows, seconds, cpu_seconds = [], [], []
    for sequence, k, mesh, truth in targets:
        start, cpu = time.perf_counter(), time.process_time()
        points, diag = initialise_landmarks(ref_v, ref_f, ref_lm, mesh.vertices, mesh.faces)
        seconds.append(time.perf_counter() - start)
        cpu_seconds.append(time.process_time() - cpu)
        errors = landmark_errors_pct_iod(points, truth)
        rows.append(errors)
        print(
            f"| {sequence}/{k} | "
            + " | ".join(f"{errors[g]:.2f}" for g in groups)
            + f" | {seconds[-1]:.2f} | {diag.rigid_rms_mm:.2f} | {diag.scale:.3f} |"
        )
    mean = {g: float(np.mean([r[g] for r in rows])) for g in groups}
    print(
        "| **mean** | "
        + " | ".join(f"**{mean[g]:.2f}**" for g in groups)
        + f" | **{np.mean(seconds):.2f}** | | |"
    )
    print(
        "| thesis: repeated manual annotation | "
        + " | ".join("" for _ in groups[:-1])
        + f" | {THESIS_REPEATED_ANNOTATION_PCT_IOD:.2f} | | | |"
    )
    print(
        "| generator's simulated manual annotation (synth.annotator.sequence_pct_iod) | "
        + " | ".join("" for _ in groups[:-1])
        + f" | {config['synth']['annotator']['sequence_pct_iod']:.2f} | | | |"
    )
    print(
        f"\nseconds per frame: wall {np.mean(seconds):.2f}, CPU {np.mean(cpu_seconds):.2f} "
        f"(load average after: {os.getloadavg()[0]:.2f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="thesis")
    parser.add_argument("--pairs", type=int, default=3, help="targets (other subjects)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache", type=Path, default=None, help="keep generated frames here")
    parser.add_argument("--session-views", type=int, default=14, help="view changes per frame")
    parser.add_argument(
        "--seconds-per-click", type=float, default=3.0, help="assumed human aiming time"
    )
    args = parser.parse_args()

    from fourdface.config import load_config
    from fourdface.io.obj import read_obj
    from fourdface.landmarks.init import template_reference
    from fourdface.landmarks.view import FrameView, ViewParams

    config = load_config(preset=args.preset, overrides={"seed": args.seed})
    out = args.cache or Path(tempfile.mkdtemp(prefix="fourdface_lminit_"))
    print(f"# landmark initialisation, preset {args.preset}, seed {args.seed}")
    print(f"# {time.strftime('%Y-%m-%d %H:%M:%S %Z')}, {platform.node()}, {os.cpu_count()} CPUs")
    frames = _pairs(config, args.pairs)
    meshes = []
    for sequence, k in frames:
        path, truth = synthetic_frame(config, "psych", sequence, k, out)
        mesh = read_obj(path)
        meshes.append((sequence, k, mesh, truth))
        print(
            f"# frame psych/{sequence}/{k}: {len(mesh.vertices)} vertices, {len(mesh.faces)} faces"
        )
    ref_name, ref_k, reference, ref_truth = meshes[0]
    template = template_reference()
    references = [
        (
            f"psych/{ref_name} frame {ref_k} (another subject, true landmarks)",
            (reference.vertices, reference.faces, ref_truth),
        ),
        ("the synthetic template face (no annotated frame in the data root)", template),
    ]
    for described, (ref_v, ref_f, ref_lm) in references:
        _error_table(described, ref_v, ref_f, ref_lm, meshes[1:], config)

    # render latency of the annotation tool at this size, and a scripted session
    view = FrameView(reference)
    view.render(ViewParams(), ref_truth)  # first call compiles the shaders
    renders, render_cpu, picks = [], [], []
    load_before = os.getloadavg()[0]
    for i in range(20):
        p = ViewParams(yaw=-40.0 + 4.0 * i, pitch=5.0 * np.sin(i), zoom=1.0 + 0.05 * i)
        start, cpu = time.perf_counter(), time.process_time()
        view.render(p, ref_truth)
        renders.append(time.perf_counter() - start)
        render_cpu.append(time.process_time() - cpu)
        pixel = view.project(p, ref_truth[8:9])[0]  # the nose tip
        start = time.perf_counter()
        view.pick(p, pixel[0], pixel[1])
        picks.append(time.perf_counter() - start)
    print()
    print(
        f"annotation tool, {len(reference.vertices)}-vertex frame, 640 x 640 px: server render "
        f"+ JPEG + 28 markers per view change median {1000 * np.median(renders):.1f} ms "
        f"(max {1000 * np.max(renders):.1f}; CPU time of all threads "
        f"{1000 * np.median(render_cpu):.1f}), pick median {1000 * np.median(picks):.1f} ms; "
        f"load average {load_before:.2f} before, {os.getloadavg()[0]:.2f} after"
    )
    # scripted session: 28 clicks (pick + re-render each) and view changes, as the page does
    session_views = args.session_views
    start = time.perf_counter()
    points = np.full((28, 3), np.nan)
    p = ViewParams(zoom=2.0)
    for k in range(28):
        if k % max(1, 28 // max(session_views, 1)) == 0:
            p = ViewParams(yaw=15.0 * np.sin(k), pitch=5.0, zoom=2.0)
            view.render(p, points)
        pixel = view.project(p, ref_truth[k : k + 1])[0]
        hit = view.pick(p, pixel[0], pixel[1])
        if hit is not None:
            points[k] = hit["point"]
        view.render(p, points)
    machine = time.perf_counter() - start
    human = 28 * args.seconds_per_click
    print(
        f"scripted session: 28 clicks, {session_views} view changes: {machine:.2f} s of "
        f"machine time; with {args.seconds_per_click:.1f} s of aiming per click (assumed) "
        f"about {(machine + human) / 60:.1f} min per frame by hand, less when the "
        "automatic initialisation is accepted and only corrected"
    )


if __name__ == "__main__":
    main()
