"""Dense within-sequence correspondence against the synthetic ground truth (issue #21).

For each sequence of a workflow run (its cleaned frames under ``WORK/clean`` and the data
root's truth), the annotated frame's face vertices (within ``--radius`` mm of its true
landmarks) are carried to every ``--every``-th frame by

* ``dense``: :class:`fourdface.register.dense.DenseReference` (rigid ICP + closest point,
  then DIS residual flow in the annotated UTM's layout), and ``prior`` (the same without
  the flow);
* ``tps``: the thesis's way, a thin-plate spline from the annotated frame's landmarks to
  frame t's landmarks of a track file (``--tracks DIR``, e.g. the run's
  ``WORK/track/psych``), snapped onto t; and ``tps_truth`` from the true landmarks.

The true position of each vertex in frame t is that of its canonical chart coordinate
(:mod:`fourdface.register.evaluate`). Prints mean and 95th percentile (mm) per method and
face region (eyes, lower lids, nose, mouth, cheeks, rest), and CPU s per frame. Run::

    python benchmarks/dense_correspondence.py data/synthetic/default work/default \\
        --preset default --sequences A_D_closed_01 D_ND_open_01 --every 3 \\
        [--set refinement_iterations=10 icp_points=300]

The map's parameters are the preset's ``dense`` section, with ``--set`` overrides of
:class:`~fourdface.register.dense.DenseParams` fields.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from dataclasses import fields, replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from fourdface.config import load_config, synth_config  # noqa: E402
from fourdface.io.cleaned import cleaned_frame_sources  # noqa: E402
from fourdface.io.landmarks import LANDMARK_NAMES, read_landmark_track  # noqa: E402
from fourdface.io.manifest import frame_name  # noqa: E402
from fourdface.io.obj import read_obj  # noqa: E402
from fourdface.io.truth import read_canonical  # noqa: E402
from fourdface.mesh.frame import FrameSurface  # noqa: E402
from fourdface.register.dense import DenseParams, DenseReference  # noqa: E402
from fourdface.register.evaluate import ChartPositions, canonical_of  # noqa: E402
from fourdface.register.snap import SurfaceSnapper  # noqa: E402
from fourdface.register.tps import fit_tps  # noqa: E402
from fourdface.synth.plan import plan_manifest  # noqa: E402

REGIONS = {
    "lower_lids": ("eye_r_lower", "eye_l_lower"),
    "eyes": tuple(n for n in LANDMARK_NAMES if n.startswith("eye_")),
    "nose": tuple(n for n in LANDMARK_NAMES if n.startswith("nose")),
    "mouth": tuple(n for n in LANDMARK_NAMES if n.startswith("lip") or n.startswith("mouth")),
    "chin": ("chin",),
}


def dense_frame(path: Path) -> FrameSurface:
    mesh = read_obj(path)
    return FrameSurface(mesh.vertices, mesh.faces, mesh.vertex_uv(), mesh.texture)


def dense_params(section: dict, overrides: list[str]) -> DenseParams:
    """The preset's :class:`DenseParams` with ``FIELD=VALUE`` overrides (typed as the field's
    default)."""
    params = DenseParams.from_mapping(section)
    for item in overrides:
        name, _, value = item.partition("=")
        if name not in {f.name for f in fields(DenseParams)}:
            raise SystemExit(f"--set {item}: DenseParams has no field {name!r}")
        params = replace(params, **{name: type(getattr(params, name))(value)})
    return params


def region_of(points: np.ndarray, landmarks: np.ndarray) -> np.ndarray:
    """The region name of each point: that of its nearest landmark's group."""
    group = np.array(["rest"] * len(LANDMARK_NAMES), dtype=object)
    for name, members in reversed(list(REGIONS.items())):
        for k, n in enumerate(LANDMARK_NAMES):
            if n in members:
                group[k] = name
    _, nearest = cKDTree(landmarks).query(points)
    return group[nearest]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("data_root", type=Path)
    parser.add_argument("work", type=Path, help="the run's work folder of the preset")
    parser.add_argument("--preset", default="default", help="the synthetic data set's preset")
    parser.add_argument("--dataset", default="psych")
    parser.add_argument("--sequences", nargs="*")
    parser.add_argument("--every", type=int, default=3)
    parser.add_argument("--radius", type=float, default=25.0)
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="DenseParams fields over the preset's `dense` section, e.g. flow=none",
    )
    parser.add_argument(
        "--tracks", type=Path, help="also TPS from these tracks (a folder of <sequence>.csv)"
    )
    args = parser.parse_args()

    config = load_config(preset=args.preset)
    manifest = plan_manifest(synth_config(config))
    names = args.sequences or [s.sequence for s in manifest.select(args.dataset)][:3]
    params = dense_params(config["dense"], args.set)
    rows = []
    for name in names:
        seq = manifest.get(args.dataset, name)
        truth_dir = args.data_root / "truth" / args.dataset / name
        _, true_points, _ = read_landmark_track(truth_dir / "landmarks.csv")
        sources = cleaned_frame_sources(args.work / "clean" / args.dataset / name / "qc.csv")
        tracked = None
        if args.tracks:
            _, tracked, _ = read_landmark_track(args.tracks / f"{name}.csv")
        a = seq.annotated_frame
        ref_mesh = read_obj(sources.loc[a, "path"])
        raw_a = read_obj(args.data_root / seq.path / f"{frame_name(a)}.obj", load_texture=False)
        st_a = canonical_of(
            ref_mesh.vertices, raw_a.vertices, read_canonical(truth_dir / f"{frame_name(a)}.npz")
        )
        distance, _ = cKDTree(true_points[a]).query(ref_mesh.vertices)
        chosen = np.flatnonzero((distance <= args.radius) & np.isfinite(st_a).all(axis=1))
        region = region_of(ref_mesh.vertices[chosen], true_points[a])
        ref_frame = FrameSurface(
            ref_mesh.vertices, ref_mesh.faces, ref_mesh.vertex_uv(), ref_mesh.texture
        )
        start = time.process_time()
        reference = DenseReference(ref_frame, true_points[a], params)
        setup = time.process_time() - start
        prior_ref = DenseReference(ref_frame, true_points[a], replace(params, flow="none"))
        uv_a = ref_frame.uv[chosen]
        for t in range(0, seq.n_frames, args.every):
            if t == a:
                continue
            target = dense_frame(sources.loc[t, "path"])
            raw_t = read_obj(args.data_root / seq.path / f"{frame_name(t)}.obj", load_texture=False)
            truth = ChartPositions(
                raw_t.vertices, read_canonical(truth_dir / f"{frame_name(t)}.npz")
            )(st_a[chosen])
            start = time.process_time()
            found, _ = reference.map_to(target).surface_points(uv_a)
            seconds = time.process_time() - start
            methods = {"dense": found.xyz(target.vertices, target.faces)}
            found, _ = prior_ref.map_to(target).surface_points(uv_a)
            methods["prior"] = found.xyz(target.vertices, target.faces)
            snapper = SurfaceSnapper(target.vertices, target.faces)
            landmark_sets = {"tps_truth": (true_points[a], true_points[t])}
            if tracked is not None:  # from the annotation (tracked[a]) to the track
                landmark_sets["tps"] = (tracked[a], tracked[t])
            for method, (source, lm) in landmark_sets.items():
                warped = fit_tps(source, lm)(ref_mesh.vertices[chosen])
                methods[method] = snapper(warped).surface.xyz(target.vertices, target.faces)
            for method, xyz in methods.items():
                err = np.linalg.norm(xyz - truth, axis=1)
                ok = np.isfinite(err)
                for reg in ["all", *REGIONS, "rest"]:
                    sel = ok & ((region == reg) if reg != "all" else True)
                    if sel.any():
                        rows.append(
                            {
                                "sequence": name,
                                "frame": t,
                                "method": method,
                                "region": reg,
                                "mean_mm": err[sel].mean(),
                                "p95_mm": np.percentile(err[sel], 95),
                                "seconds": seconds if method == "dense" else np.nan,
                            }
                        )
        print(f"{name}: {len(chosen)} vertices, setup {setup:.2f} s", flush=True)
    table = pd.DataFrame(rows)
    summary = table.groupby(["method", "region"]).agg(
        mean_mm=("mean_mm", "mean"),
        p95_mm=("p95_mm", "mean"),
        frames=("frame", "count"),
        cpu_s=("seconds", "mean"),
    )
    print(summary.round(3).to_string())


if __name__ == "__main__":
    main()
