"""Registration between subjects against the synthetic ground truth (issue #35).

The mask is cut from the mask subject's annotated frame (``auto_mask``, the preset's
``register.mask_margin_iod``) as the workflow does; every listed sequence's annotated
frame is registered to it by a variant ``SPLINE[+REFINEMENT]``:

* ``SPLINE``: the landmark spline from the mask's 28 landmarks to the frame's, snapped
  (:func:`fourdface.register.frames.register_frame`, ``register.spline``):
  ``thin_plate`` (today's) or ``biharmonic``;
* ``+flow[:k=v,...]``: then the texture-aware refinement
  (:func:`between_flow.refine_by_flow`, beside this script): the frame's UTM pulled back into the
  mask subject's UTM layout through that correspondence, the DIS residual flow between
  the two, each mask vertex moved by it and put on the frame's surface;
* ``+nricp``: then trimesh's non-rigid ICP (Amberg) from the warped mask to the frame
  (needs ``rtree``).

Landmarks (``--landmarks``): ``annotation`` (each sequence's own annotation, and the mask
subject's for the mask), ``truth`` (the generator's true landmarks for both) or
``subject``, a stand-in for the workflow's subject-mean annotation
(``register.annotation: subject``): the truth plus 0.41 times the annotation's error
(the share the README measured for the subject means). The true
position of each mask vertex is that of its canonical chart coordinate on the mask's frame
(:mod:`fourdface.register.evaluate`); errors are % of the target frame's true IOD, mean
and p95 over the mask vertices, per sequence and per face region. Run::

    python benchmarks/between_subjects.py RUN --variants thin_plate biharmonic \
        biharmonic+flow:pre=norm,alpha=200 [--landmarks truth subject annotation]

with ``RUN`` a run folder holding ``data/synthetic/default`` and ``work/default``. A flow
variant's fields: ``alpha`` (DIS refinement smoothness), ``passes`` (warping passes),
``preset`` (``ultrafast`` / ``fast`` / ``medium``), ``pre`` (``none``, ``clahe``,
``norm``: local mean and contrast removed, ``grad``: gradient magnitude),
``iterations`` (DIS refinement iterations), ``patch`` (patch stride), ``blur`` (the
scale of ``norm`` / ``grad``, texels), ``gain`` (share of the flow applied), ``pull=warp``
(the target's UTM pulled back over the whole crop through the spline, not only over the
mask's triangles).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from between_flow import BetweenParams, refine_by_flow  # noqa: E402
from dense_correspondence import REGIONS, region_of  # noqa: E402

from fourdface.config import load_config, synth_config  # noqa: E402
from fourdface.io.cleaned import cleaned_frame_sources, read_frame_surface  # noqa: E402
from fourdface.io.landmarks import (  # noqa: E402
    inter_ocular_distance,
    read_landmark_track,
    write_landmark_track,
)
from fourdface.io.manifest import frame_files, frame_name  # noqa: E402
from fourdface.io.obj import read_obj  # noqa: E402
from fourdface.io.truth import read_canonical  # noqa: E402
from fourdface.register.dense import DenseParams  # noqa: E402
from fourdface.register.evaluate import ChartPositions, canonical_of  # noqa: E402
from fourdface.register.frames import register_frame  # noqa: E402
from fourdface.register.mask import auto_mask  # noqa: E402
from fourdface.register.tps import fit_tps  # noqa: E402
from fourdface.stages.register import register_frames  # noqa: E402
from fourdface.stages.register_eval import evaluate_sequence  # noqa: E402
from fourdface.synth.plan import plan_manifest  # noqa: E402

SEQUENCES = [
    "A_D_open_01",
    "A_ND_closed_01",
    "B_D_open_01",
    "B_ND_closed_01",
    "C_D_open_01",
    "C_ND_open_01",
    "D_D_open_01",
    "D_ND_open_01",
]
SUBJECT_SHARE = 0.41


def flow_params(spec: str) -> BetweenParams:
    """``flow[:k=v,...]`` -> :class:`BetweenParams`."""
    _, _, rest = spec.partition(":")
    kw: dict = {}
    names = {
        "alpha": ("alpha", float),
        "passes": ("passes", int),
        "preset": ("preset", str),
        "pre": ("preprocess", str),
        "iterations": ("iterations", int),
        "patch": ("patch_stride", int),
        "blur": ("blur", float),
        "gain": ("gain", float),
        "pull": (None, str),
    }
    for item in filter(None, rest.split(",")):
        key, _, value = item.partition("=")
        name, kind = names[key]
        if name is not None:
            kw[name] = kind(value)
    return BetweenParams(**kw)


def nricp(mask_faces: np.ndarray, warped: np.ndarray, target) -> np.ndarray:
    """trimesh's non-rigid ICP (Amberg) of the TPS-warped mask onto the target."""
    import trimesh
    from trimesh.registration import nricp_amberg

    source = trimesh.Trimesh(warped, mask_faces, process=False)
    goal = trimesh.Trimesh(target.vertices, target.faces, process=False)
    steps = [[0.02, 3, 0.5, 10], [0.007, 3, 0.5, 10], [0.002, 3, 0.5, 10]]
    return np.asarray(nricp_amberg(source, goal, steps=steps, distance_threshold=5.0))


def through_dense(
    seq, data: Path, work: Path, mask, mask_st, landmarks, spline, dense, every
) -> pd.DataFrame:
    """Every ``every``-th frame of ``seq`` registered as the workflow's ``register_chunk``
    does with ``register.method: dense`` (the annotated frame by ``spline`` from
    ``landmarks``), and its rows of :func:`~fourdface.stages.register_eval.evaluate_sequence`."""
    clean_qc = work / "clean" / seq.dataset / seq.sequence / "qc.csv"
    truth_dir = data / "truth" / seq.dataset / seq.sequence
    frames = sorted({seq.annotated_frame, *range(0, seq.n_frames, every)})
    with tempfile.TemporaryDirectory() as tmp:
        track = write_landmark_track(
            Path(tmp) / "annotation.csv", [seq.annotated_frame], landmarks[None]
        )
        out = Path(tmp) / "0000"
        register_frames(
            mask,
            clean_qc,
            track,
            frames,
            out,
            texture_size=64,
            method="dense",
            annotated_frame=seq.annotated_frame,
            dense=dense,
            spline=spline,
        )
        return evaluate_sequence(
            [out], mask.faces, mask_st, clean_qc, frame_files(data, seq), truth_dir
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path, help="run folder (data/synthetic/PRESET, work/PRESET)")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--dataset", default="psych")
    parser.add_argument("--sequences", nargs="*", default=SEQUENCES)
    parser.add_argument("--mask-sequence", default="A_D_open_01")
    parser.add_argument(
        "--variants",
        nargs="*",
        default=["thin_plate", "biharmonic", "biharmonic+flow:pre=norm,alpha=200"],
    )
    parser.add_argument("--landmarks", nargs="*", default=["annotation", "truth"])
    parser.add_argument("--csv", type=Path, help="write the per-vertex-region rows here")
    parser.add_argument(
        "--through-dense",
        type=int,
        metavar="EVERY",
        help="also register every EVERY-th frame of each sequence as the workflow does "
        "(register.method: dense, each SPLINE variant for the annotated frame) and measure "
        "those frames",
    )
    args = parser.parse_args()

    config = load_config(preset=args.preset)
    manifest = plan_manifest(synth_config(config))
    data = args.run / "data" / "synthetic" / args.preset
    work = args.run / "work" / args.preset
    margin = float(config["register"]["mask_margin_iod"])

    def load(name: str):
        seq = manifest.get(args.dataset, name)
        a = seq.annotated_frame
        truth_dir = data / "truth" / args.dataset / name
        _, true_points, _ = read_landmark_track(truth_dir / "landmarks.csv")
        true_frames, _, _ = read_landmark_track(truth_dir / "landmarks.csv")
        true_lm = true_points[list(true_frames).index(a)]
        ann_frames, ann_points, _ = read_landmark_track(
            data / "annotations" / args.dataset / f"{name}.csv"
        )
        ann_lm = ann_points[list(ann_frames).index(a)]
        sources = cleaned_frame_sources(work / "clean" / args.dataset / name / "qc.csv")
        frame = read_frame_surface(sources.loc[a, "path"])
        raw = read_obj(data / seq.path / f"{frame_name(a)}.obj", load_texture=False)
        canonical = read_canonical(truth_dir / f"{frame_name(a)}.npz")
        # the workflow's subject-mean annotation is off the truth by about SUBJECT_SHARE
        # times one annotation's error (benchmarks/README.md): a stand-in for it
        subject_lm = true_lm + SUBJECT_SHARE * (ann_lm - true_lm)
        lms = {"annotation": ann_lm, "truth": true_lm, "subject": subject_lm}
        return frame, lms, raw, canonical, true_lm

    ref_frame, ref_lm, ref_raw, ref_canonical, ref_true = load(args.mask_sequence)
    ref_st = canonical_of(ref_frame.vertices, ref_raw.vertices, ref_canonical)
    targets = {name: load(name) for name in args.sequences}
    rows = []
    for which in args.landmarks:
        mask = auto_mask(ref_frame.vertices, ref_frame.faces, ref_lm[which], margin)
        mask_st = ref_st[mask.source_vertices]
        mask_uv = ref_frame.uv[mask.source_vertices]
        region = region_of(mask.vertices, ref_true)
        for name, (frame, lms, raw, canonical, true_lm) in targets.items():
            truth = ChartPositions(raw.vertices, canonical)(mask_st)
            iod = float(inter_ocular_distance(true_lm))
            base: dict[str, object] = {}
            for variant in args.variants:
                spline, _, refine = variant.partition("+")
                start = time.process_time()
                if spline not in base:
                    base[spline] = register_frame(
                        mask, frame.vertices, frame.faces, lms[which], uv=frame.uv, spline=spline
                    )
                registered = base[spline]
                if not refine:
                    xyz = registered.vertices
                elif refine.startswith("flow"):
                    warp = fit_tps(mask.landmarks, lms[which], spline)
                    xyz = refine_by_flow(
                        ref_frame,
                        mask_uv,
                        mask.faces,
                        frame,
                        registered.uv,
                        registered.vertices,
                        flow_params(refine),
                        warp if "pull=warp" in refine else None,
                    ).xyz(frame.vertices, frame.faces)
                elif refine == "nricp":
                    moved = nricp(mask.faces, registered.warped, frame)
                    found, _ = frame.closest(moved)
                    xyz = found.xyz(frame.vertices, frame.faces)
                else:
                    raise SystemExit(f"unknown refinement {refine!r}")
                seconds = time.process_time() - start
                err = 100.0 * np.linalg.norm(xyz - truth, axis=1) / iod
                ok = np.isfinite(err)
                for reg in ["all", *REGIONS, "rest"]:
                    sel = ok & ((region == reg) if reg != "all" else True)
                    if sel.any():
                        rows.append(
                            {
                                "landmarks": which,
                                "sequence": name,
                                "subject": name[0],
                                "variant": variant,
                                "region": reg,
                                "mean": err[sel].mean(),
                                "p95": np.percentile(err[sel], 95),
                                "n": int(sel.sum()),
                                "cpu_s": seconds,
                            }
                        )
            print(f"{which} {name}: done", flush=True)
    if args.through_dense:
        dense_rows = []
        for which in args.landmarks:
            mask = auto_mask(ref_frame.vertices, ref_frame.faces, ref_lm[which], margin)
            mask_st = ref_st[mask.source_vertices]
            for name in args.sequences:
                for spline in dict.fromkeys(v.partition("+")[0] for v in args.variants):
                    table = through_dense(
                        manifest.get(args.dataset, name),
                        data,
                        work,
                        mask,
                        mask_st,
                        targets[name][1][which],
                        spline,
                        DenseParams.from_mapping(config["dense"]),
                        args.through_dense,
                    )
                    dense_rows.append(
                        {
                            "landmarks": which,
                            "sequence": name,
                            "subject": name[0],
                            "spline": spline,
                            "frames": len(table),
                            "mean": table["error_pct_iod"].mean(),
                            "p95": table["error_p95_pct_iod"].mean(),
                            "cpu_s": table["seconds"].mean(),
                        }
                    )
                print(f"{which} {name}: through the dense map", flush=True)
        dense = pd.DataFrame(dense_rows)
        print("\nthrough the dense map, every frame's mean / p95 (% IOD), mean over frames")
        print(
            dense.pivot_table(
                index=["landmarks", "spline"], columns="subject", values=["mean", "p95"]
            ).round(2)
        )
        others = dense[dense.subject != args.mask_sequence[0]]
        print(others.groupby(["landmarks", "spline"])[["mean", "p95", "frames"]].mean().round(3))
    table = pd.DataFrame(rows)
    if args.csv:
        table.to_csv(args.csv, index=False)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_columns", None)
    allr = table[table.region == "all"]
    print("\n% IOD mean / p95 over mask vertices, by subject (mean over its sequences)")
    print(
        allr.pivot_table(
            index=["landmarks", "variant"], columns="subject", values=["mean", "p95"]
        ).round(2)
    )
    others = allr[allr.subject != args.mask_sequence[0]]
    print("\nnot the mask's subject: mean / p95 / CPU s")
    print(others.groupby(["landmarks", "variant"])[["mean", "p95", "cpu_s"]].mean().round(3))
    print("\nby region, not the mask's subject (mean % IOD)")
    reg = table[(table.subject != args.mask_sequence[0])]
    print(reg.pivot_table(index=["landmarks", "variant"], columns="region", values="mean").round(2))


if __name__ == "__main__":
    main()
