"""The dense map's landmarks against the truth's expression motion, for variants of its
parameters, in one process (issue #35).

    python benchmarks/dense_motion.py RUN SEQUENCE ... [--preset default] [--every 3] \\
        [--truth-annotation] [--variants NAME=FIELD=VALUE,FIELD=VALUE ...]

``RUN`` is a workflow run on a synthetic preset that has at least cleaned the sequences
(``RUN/data/synthetic/<preset>`` and ``RUN/work/<preset>/clean``; e.g. ``snakemake
--config preset=default -- work/default/track/psych/A_D_open_01.csv``). Each sequence's
annotated frame and every ``--every``-th frame are read once; for each variant (the
preset's ``dense`` section with ``FIELD=VALUE`` overrides of
:class:`~fourdface.register.dense.DenseParams`; a tuple field takes ``a:b``) the
annotation's 28 landmarks are carried to those frames by the dense map, and the head's
motion is taken out of the tracked and the true landmarks alike
(``expression_motion.expression_displacement``). Per landmark pair and smile type (``_D_``
/ ``_ND_`` in the sequence's name) it prints the mean over sequences of the largest true
displacement, the gain, the mean motion error (mm) and r^2, as ``expression_motion.py``
does, and the map's CPU s per frame. ``--truth-annotation`` starts from the true landmarks
instead of the simulated annotator's, to tell the annotation's share of the error from
the map's.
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
from expression_motion import (  # noqa: E402
    PAIRS,
    expression_displacement,
    motion_stats,
    motion_table,
)

from fourdface.config import DenseParams, load_config, synth_config  # noqa: E402
from fourdface.io.cleaned import cleaned_frame_sources, read_frame_surface  # noqa: E402
from fourdface.io.landmarks import LANDMARK_NAMES, read_landmark_track, read_landmarks  # noqa: E402
from fourdface.register.dense import DenseReference  # noqa: E402
from fourdface.synth.plan import plan_manifest  # noqa: E402

GROUPS = {**PAIRS, "all 28": tuple(LANDMARK_NAMES)}


def variant(params: DenseParams, spec: str) -> DenseParams:
    """``params`` with the ``FIELD=VALUE,...`` overrides of ``spec`` (typed as the field)."""
    names = {f.name for f in fields(DenseParams)}
    for item in filter(None, spec.split(",")):
        name, _, value = item.partition("=")
        if name not in names:
            raise SystemExit(f"{item}: DenseParams has no field {name!r}")
        kind = type(getattr(params, name))
        typed = tuple(float(x) for x in value.split(":")) if kind is tuple else kind(value)
        params = replace(params, **{name: typed})
    return params


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("sequences", nargs="+")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--every", type=int, default=3)
    parser.add_argument("--truth-annotation", action="store_true")
    parser.add_argument("--variants", nargs="*", default=["config="])
    args = parser.parse_args()
    config = load_config(preset=args.preset)
    data = args.run / "data" / "synthetic" / args.preset
    work = args.run / "work" / args.preset
    planned = {s.sequence: s for s in plan_manifest(synth_config(config)).select("psych")}
    frames = {}
    for name in args.sequences:
        paths = list(cleaned_frame_sources(work / "clean" / "psych" / name / "qc.csv")["path"])
        annotated = planned[name].annotated_frame
        _, truth, _ = read_landmark_track(data / "truth" / "psych" / name / "landmarks.csv")
        annotation = (
            truth[annotated]
            if args.truth_annotation
            else read_landmarks(data / "annotations" / "psych" / f"{name}.csv")
        )
        off = np.linalg.norm(annotation - truth[annotated], axis=1)
        print(
            f"{name}: annotation off the truth {off.mean():.2f} mm (lip corners "
            f"{off[LANDMARK_NAMES.index('lip_corner_r')]:.2f}, "
            f"{off[LANDMARK_NAMES.index('lip_corner_l')]:.2f})"
        )
        chosen = sorted(set(range(0, len(paths), args.every)) | {annotated})
        surfaces = {k: read_frame_surface(paths[k]) for k in chosen}
        frames[name] = annotated, annotation, truth[chosen], chosen, surfaces
    base = DenseParams.from_mapping(config["dense"])
    for item in args.variants:
        label, _, spec = item.partition("=")
        params = variant(base, spec)
        rows: dict[tuple[str, str], list[tuple[float, float, float, float]]] = {}
        cpu, maps = 0.0, 0
        for name, (annotated, annotation, truth, chosen, surfaces) in frames.items():
            anchor = surfaces[annotated]
            reference = DenseReference(anchor, annotation, params)
            on_anchor, _ = anchor.closest(annotation)
            uv = on_anchor.uv(anchor.uv, anchor.faces)
            points = np.empty((len(chosen), len(LANDMARK_NAMES), 3))
            for j, k in enumerate(chosen):
                if k == annotated:
                    points[j] = on_anchor.xyz(anchor.vertices, anchor.faces)
                    continue
                start = time.process_time()
                found, _ = reference.map_to(surfaces[k]).surface_points(uv)
                cpu, maps = cpu + time.process_time() - start, maps + 1
                points[j] = found.xyz(surfaces[k].vertices, surfaces[k].faces)
            at = chosen.index(annotated)
            true, got = expression_displacement(truth, at), expression_displacement(points, at)
            kind = "D" if "_D_" in name else "ND"
            for group, names in GROUPS.items():
                idx = [LANDMARK_NAMES.index(n) for n in names]
                rows.setdefault((group, kind), []).append(motion_stats(true[:, idx], got[:, idx]))
        print(f"\n{label} ({spec or 'the preset'}): {cpu / max(maps, 1):.3f} CPU s per frame")
        print(motion_table(rows))


if __name__ == "__main__":
    main()
