"""Dense registration (TPS + snapping) against trimesh's non-rigid ICP (issue #6, "Measure").

Generates synthetic raw frames (fixed seed) into a temporary folder and cleans them with
the library (``thesis`` preset's ``clean``/``utm`` sections, ``--vertices`` ``v`` lines per
raw frame): the annotated frame of subject A's first psych sequence (the reference the
mask is cut from, ``register.mask_margin_iod`` of the config) and ``--frames`` frames of the
first psych sequence of each other subject. Then, on one core, for every frame:

* **fourdface**: :func:`fourdface.register.register_frame` (TPS from the mask's landmarks
  to the frame's *true* landmarks, snapping, registered texture map of
  ``--texture-size``);
* **nricp**: :func:`trimesh.registration.nricp_amberg` from the mask to the cleaned frame
  with the same 28 landmark correspondences (mask landmarks as barycentric points on the
  mask, the frame's true landmarks as targets; default steps), geometry only.

Both are measured with :func:`fourdface.register.evaluate.frame_errors` against the
synthetic ground truth: correspondence error (mm, % IOD; mean and 95th percentile over the
mask's vertices), distance registered -> frame surface, and frame face region ->
registered surface. Times are CPU seconds of the process (``time.process_time``; wall in
brackets); reading files is not timed. Run from the repository root::

    python benchmarks/registration.py --vertices 30000 --frames 2

The script pins itself to CPU 0 and sets the BLAS/OpenMP/llvmpipe thread counts to 1
before numpy is imported.
"""

from __future__ import annotations

import os

for _var in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "LP_NUM_THREADS",
):
    os.environ.setdefault(_var, "1")
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import argparse  # noqa: E402
import datetime  # noqa: E402
import platform  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import trimesh  # noqa: E402

from fourdface.config import load_config, synth_config  # noqa: E402
from fourdface.io.obj import read_obj  # noqa: E402
from fourdface.io.truth import read_canonical  # noqa: E402
from fourdface.mesh.surface import closest_surface_points  # noqa: E402
from fourdface.preprocess import CleanParams, UtmParams  # noqa: E402
from fourdface.register import auto_mask, register_frame  # noqa: E402
from fourdface.register.evaluate import canonical_of, frame_errors  # noqa: E402
from fourdface.stages.clean import preprocess_frame  # noqa: E402
from fourdface.stages.synth import synth_frame  # noqa: E402
from fourdface.synth import face  # noqa: E402
from fourdface.synth.generate import expression_track, sequence_scenario  # noqa: E402
from fourdface.synth.identity import identity_for  # noqa: E402
from fourdface.synth.plan import plan_manifest  # noqa: E402


def make_frames(config: dict[str, Any], n_frames: int, out: Path) -> list[dict[str, Any]]:
    """The reference frame (first) and ``n_frames`` frames per other subject, cleaned."""
    manifest = plan_manifest(synth_config(config))
    subjects = manifest.subjects
    plan = [(manifest.select("psych", subjects[0])[0], None)]
    for subject in subjects[1:]:
        plan.append((manifest.select("psych", subject)[0], n_frames))
    frames = []
    for seq, count in plan:
        identity = identity_for(seq.subject, config["seed"])
        track = expression_track(synth_config(config), sequence_scenario(synth_config(config), seq))
        picks = (
            [seq.annotated_frame]
            if count is None
            else np.linspace(0, seq.n_frames - 1, count).round().astype(int).tolist()
        )
        for k in picks:
            folder = out / seq.sequence
            folder.mkdir(parents=True, exist_ok=True)
            expression = track.at(k)
            synth_frame(synth_config(config), seq, identity, expression, k, folder, folder)
            raw = folder / f"frame_{k:05d}.obj"
            cleaned = folder / f"clean_{k:05d}.obj"
            preprocess_frame(
                raw,
                cleaned,
                clean=CleanParams.from_mapping(config["clean"]),
                utm=UtmParams.from_mapping(config["utm"]),
            )
            frames.append(
                {
                    "sequence": seq.sequence,
                    "frame": k,
                    "raw": read_obj(raw, load_texture=False),
                    "cleaned": read_obj(cleaned),
                    "canonical": read_canonical(folder / f"frame_{k:05d}.npz"),
                    "landmarks": face.landmarks(identity, expression),
                }
            )
            print(f"made {seq.sequence} frame {k}", flush=True)
    return frames


def run_nricp(mask, cleaned, landmarks) -> np.ndarray:
    """trimesh's Amberg non-rigid ICP from the mask to a frame, same landmarks."""
    source = trimesh.Trimesh(mask.vertices, mask.faces, process=False)
    target = trimesh.Trimesh(cleaned.vertices, cleaned.faces, process=False)
    on_mask, _ = closest_surface_points(mask.landmarks, mask.vertices, mask.faces)
    return np.asarray(
        trimesh.registration.nricp_amberg(
            source,
            target,
            source_landmarks=(on_mask.face, on_mask.bary),
            target_positions=landmarks,
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--vertices", type=int, default=30000, help="v lines per raw frame")
    parser.add_argument("--frames", type=int, default=2, help="frames per other subject")
    parser.add_argument("--texture-size", type=int, default=512)
    parser.add_argument("--atlas-size", type=int, default=1024, help="raw atlas side, px")
    parser.add_argument("--no-nricp", action="store_true", help="skip the baseline")
    args = parser.parse_args()
    config = load_config(preset="thesis")
    config["synth"]["vertices"] = args.vertices
    config["synth"]["atlas_size"] = args.atlas_size
    config["utm"]["size"] = min(config["utm"]["size"], 2 * args.texture_size)
    print(f"{datetime.datetime.now().isoformat(timespec='seconds')} {platform.node()}")
    print(f"load average before: {os.getloadavg()}", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        frames = make_frames(config, args.frames, Path(tmp))
    reference = frames[0]
    ref = reference["cleaned"]
    mask = auto_mask(
        ref.vertices, ref.faces, reference["landmarks"], config["register"]["mask_margin_iod"]
    )
    st = canonical_of(ref.vertices, reference["raw"].vertices, reference["canonical"])
    st = st[mask.source_vertices]
    print(f"mask: {len(mask)} vertices, {len(mask.faces)} faces (frame: {len(ref.vertices)})")
    rows = []
    for frame in frames:
        cleaned = frame["cleaned"]
        methods = {
            "fourdface": lambda c=cleaned, f=frame: (
                register_frame(
                    mask,
                    c.vertices,
                    c.faces,
                    f["landmarks"],
                    uv=c.vertex_uv(),
                    utm=c.texture,
                    texture_size=args.texture_size,
                ).vertices
            )
        }
        if not args.no_nricp:
            methods["nricp"] = lambda c=cleaned, f=frame: run_nricp(mask, c, f["landmarks"])
        for name, run in methods.items():
            cpu, wall = time.process_time(), time.perf_counter()
            vertices = run()
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            errors = frame_errors(
                vertices,
                mask.faces,
                st,
                cleaned.vertices,
                cleaned.faces,
                frame["raw"].vertices,
                frame["canonical"],
                frame["landmarks"],
            ).summary()
            row = {"method": name, "sequence": frame["sequence"], "frame": frame["frame"]}
            row.update(errors, cpu_s=cpu, wall_s=wall)
            rows.append(row)
            print(
                f"{name:9s} {frame['sequence']:14s} {frame['frame']:3d}: "
                f"{errors['error_mm']:.3f} mm ({errors['error_pct_iod']:.2f} % IOD), p95 "
                f"{errors['error_p95_pct_iod']:.2f} % IOD, to surface "
                f"{errors['to_surface_mean_mm']:.2e} mm, {cpu:.3f} s ({wall:.3f} s wall)",
                flush=True,
            )
    table = pd.DataFrame(rows)
    table["inter_subject"] = table["sequence"] != reference["sequence"]
    columns = [
        "error_mm",
        "error_pct_iod",
        "error_p95_pct_iod",
        "to_surface_mean_mm",
        "from_surface_mean_mm",
        "cpu_s",
        "wall_s",
    ]
    summary = table.groupby(["method", "inter_subject"])[columns].mean()
    print(f"load average after: {os.getloadavg()}")
    print(summary.to_markdown(floatfmt=".3g"))


if __name__ == "__main__":
    main()
