"""Experiment 1's sensitivity curve: psych nested AUC against the size of the planted
Duchenne difference, through the pipeline and against the truth (issue #34).

    python benchmarks/exp1_sensitivity.py run --out DIR [--scales 0 0.5 1 2] [--seeds 3 4]
        [--conditions pipeline truth ceiling] [--texture 64] [--cores 2]
    python benchmarks/exp1_sensitivity.py report --out DIR [--permutations 100] [--cores 2]

``run`` generates, for each scale (``synth.duchenne.scale``: 0 the control, 1 the
literature's size) and seed, the psych data set alone (``conversations: 0``) and measures
experiment 1 (the workflow's grid, nested selection) under three conditions:

``pipeline``
    (a) the workflow as it runs by default (``snakemake experiment1`` in a run folder of
    this checkout; dense tracking and registration, the subject consensus).
``truth``
    (b) the thesis's registration with perfect landmarks: ``register.method: tps`` from
    the true landmarks of every frame (``register.landmarks: truth``), on the same data
    and (hard-linked) cleaned frames.
``ceiling``
    (c) the true dense correspondence: the generator's smiles sampled at 1,500 fixed
    material points, and its shaded albedo on a 64 x 64 chart grid, in an AAM built as the
    workflow builds them (``exp1_signal.exact_frames``, ``aam_bvectors``): no capture,
    cleaning, tracking, registration, shading or texture-map error. ``--texture N`` kept
    as ``ceiling-N`` draws ``N x N`` maps instead; ``--texture 0`` (``ceiling-shape``)
    the exact shape alone in a shape PCA, to tell the shape's cue from the texture's.

Each point keeps what the report needs under ``DIR/points/<scale>-seed<seed>/<condition>/``
(the classification table; for the workflow conditions also the smile table and the
b-vectors of the AAMs without each subject) and deletes its data set and work trees.
Points already kept are skipped, so an interrupted curve resumes.

``report`` prints the curves' tables (mean AUC over seeds per scale and condition), each
condition's minimum detectable effect (the scale at which the mean AUC over seeds first
crosses 0.8, by linear interpolation between measured scales) and the ratio
pipeline / ceiling, and for each kept pipeline point the thesis's per-subject selection
and the nested selection's null from ``--permutations`` within-subject label
permutations (``exp1_psych.psych_permutations``); it writes ``DIR/curve.csv`` and the
figure ``DIR/exp1_sensitivity.png``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from exp1_psych import psych_permutations, psych_subjects, read_model
from exp1_signal import (
    TEXTURE_SIZE,
    aam_bvectors,
    exact_frames,
    exact_shapes,
    material_points,
    shape_bvectors,
)
from job_times import job_table

from fourdface.config import default_values, load_config, resolve_config, run_paths

REPO = Path(__file__).resolve().parents[1]
CONDITIONS = ("pipeline", "truth", "ceiling")
WORKFLOW_SETTINGS = {
    "pipeline": {},
    "truth": {"register": {"method": "tps", "landmarks": "truth"}},
}
THRESHOLD = 0.8


def overrides(scale: float, seed: int, condition: str) -> dict:
    """The configuration of one point: psych data only, the scale, the condition's
    registration."""
    return {
        "seed": seed,
        "presets": {"default": {"synth": {"conversations": 0}}},
        "synth": {"duchenne": {"scale": float(scale)}},
        **WORKFLOW_SETTINGS.get(condition, {}),
    }


def point_config(scale: float, seed: int, condition: str) -> dict:
    """The resolved configuration of a point, merged as ``snakemake --configfile`` merges
    a file over ``config/config.yaml`` (nested mappings updated key by key)."""

    def update(base: dict, new: dict) -> dict:
        out = dict(base)
        for key, value in new.items():
            nested = isinstance(value, dict) and isinstance(base.get(key), dict)
            out[key] = update(base[key], value) if nested else value
        return out

    raw = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    return resolve_config(update(raw, overrides(scale, seed, condition)))


def point_run(scale: float, seed: int, condition: str):
    """The run folders of a workflow point (:class:`fourdface.runs.RunPaths`)."""
    return run_paths(point_config(scale, seed, condition), default_values())


def point_dir(out: Path, scale: float, seed: int) -> Path:
    return out / "points" / f"{scale:g}-seed{seed}"


def run_workflow(out: Path, scale: float, seed: int, condition: str, cores: int) -> None:
    """Experiment 1 of one workflow condition; keeps its tables and b-vectors."""
    keep = point_dir(out, scale, seed) / condition
    if (keep / "exp1_classification.csv").is_file():
        return
    config = overrides(scale, seed, condition)
    run = point_run(scale, seed, condition)
    configfile = out / "configs" / f"{scale:g}-seed{seed}-{condition}.yaml"
    configfile.parent.mkdir(parents=True, exist_ok=True)
    configfile.write_text(yaml.safe_dump(config))
    reuse = []
    if condition == "truth":  # the pipeline condition's cleaned frames, hard-linked
        reuse = ["--rerun-triggers=mtime"]
        cleaned = REPO / point_run(scale, seed, "pipeline").work / "clean"
        target = REPO / run.work / "clean"
        if cleaned.is_dir() and not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run(["cp", "-al", str(cleaned), str(target)], check=True)
    start = time.perf_counter()
    log = out / "logs" / f"{scale:g}-seed{seed}-{condition}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    with log.open("w") as handle:
        subprocess.run(
            [sys.executable, "-m", "snakemake", "--cores", str(cores), "--configfile",
             str(configfile), "--quiet=rules", *reuse, "experiment1"],
            cwd=REPO, stdout=handle, stderr=subprocess.STDOUT, check=True,
        )  # fmt: skip
    keep.mkdir(parents=True, exist_ok=True)
    model = REPO / run.work / "model" / "psych"
    for path in [*model.glob("bvectors_without_*.csv"), model / "smiles.csv"]:
        shutil.copy2(path, keep / path.name)
    shutil.copy2(REPO / run.results / "exp1_classification.csv", keep)
    (keep / "minutes.txt").write_text(f"{(time.perf_counter() - start) / 60:.1f}\n")
    jobs = job_table(REPO / run.logs / "benchmark")
    jobs.groupby("rule")[["s", "cpu_time"]].sum().to_csv(keep / "job_times.csv")
    disk = subprocess.run(
        ["du", "-sb", str(REPO / run.work.parent), str(REPO / run.data)],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    (keep / "disk_bytes.txt").write_text(disk)


def clean_up(scale: float, seed: int) -> None:
    """Delete a point's data set and its run folders (what was kept stays)."""
    for condition in WORKFLOW_SETTINGS:
        run = point_run(scale, seed, condition)
        shutil.rmtree(REPO / run.work.parent, ignore_errors=True)
    shutil.rmtree(REPO / run.data, ignore_errors=True)


def ceiling_name(texture: int) -> str:
    """The kept folder of condition (c) with ``texture`` x ``texture`` maps (0: the exact
    shape alone, no texture model)."""
    if texture == TEXTURE_SIZE:
        return "ceiling"
    return "ceiling-shape" if texture == 0 else f"ceiling-{texture}"


def run_ceiling(out: Path, scale: float, seed: int, cores: int, texture: int) -> None:
    """Condition (c): experiment 1 on the generator's exact correspondences, the AAM of
    shape and ``texture``-sided maps, or a shape PCA alone where ``texture`` is 0."""
    keep = point_dir(out, scale, seed) / ceiling_name(texture)
    if (keep / "exp1_classification.csv").is_file():
        return
    start = time.perf_counter()
    config = point_config(scale, seed, "ceiling")
    energy = config["aam"]["energy"]
    if texture:
        smiles, shapes, maps, owners = exact_frames(config, material_points(1500), texture)
        bvectors = aam_bvectors(shapes, maps, owners, energy)
    else:
        smiles, shapes, owners = exact_shapes(config, material_points(1500))
        bvectors = shape_bvectors(shapes, owners, energy)
    rows = psych_subjects(smiles, bvectors, config, cores)
    keep.mkdir(parents=True, exist_ok=True)
    rows.to_csv(keep / "exp1_classification.csv", index=False)
    (keep / "minutes.txt").write_text(f"{(time.perf_counter() - start) / 60:.1f}\n")


def collect(out: Path) -> pd.DataFrame:
    """One row per kept point and condition: scale, seed, condition, mean psych AUC and
    accuracy over the test subjects, their AUCs, minutes."""
    rows = []
    for table in sorted(out.glob("points/*/*/exp1_classification.csv")):
        scale, seed = table.parents[1].name.split("-seed")
        t = pd.read_csv(table)
        t = t[(t["subject"] != "mean") & (t.get("dataset", "psych") == "psych")]
        minutes = table.with_name("minutes.txt")
        rows.append(
            {
                "scale": float(scale),
                "seed": int(seed),
                "condition": table.parent.name,
                "auc": t["auc"].mean(),
                "accuracy": t["accuracy"].mean(),
                "subjects": " / ".join(f"{a:.2f}" for a in t["auc"]),
                "minutes": float(minutes.read_text()) if minutes.is_file() else np.nan,
            }
        )
    return pd.DataFrame(rows)


def minimum_detectable(scales: np.ndarray, aucs: np.ndarray) -> float:
    """The smallest scale at which the curve reaches :data:`THRESHOLD`, interpolating
    linearly between measured scales (NaN if it never does)."""
    order = np.argsort(scales)
    scales, aucs = np.asarray(scales)[order], np.asarray(aucs)[order]
    if aucs[0] >= THRESHOLD:
        return float(scales[0])
    for k in range(len(scales) - 1):
        (s0, s1), (a0, a1) = scales[k : k + 2], aucs[k : k + 2]
        if a0 < THRESHOLD <= a1:
            return float(s0 + (THRESHOLD - a0) * (s1 - s0) / (a1 - a0))
    return float("nan")


def kept_conditions(curve: pd.DataFrame) -> list[str]:
    """The conditions with kept points: (a), (b), then the variants of (c)."""
    names = set(curve["condition"])
    return [c for c in CONDITIONS[:2] if c in names] + sorted(names - set(CONDITIONS[:2]))


def label(condition: str) -> str:
    """A condition's legend entry."""
    if condition == "pipeline":
        return "(a) the pipeline (default)"
    if condition == "truth":
        return "(b) TPS from the true landmarks"
    if condition == "ceiling-shape":
        return "(c) exact shape alone"
    size = TEXTURE_SIZE if condition == "ceiling" else int(condition.split("-")[1])
    return f"(c) exact shape + {size} x {size} shaded texture"


def figure(curve: pd.DataFrame, path: Path) -> None:
    """The three curves: mean AUC over seeds (each seed a dot) against the scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, condition in enumerate(kept_conditions(curve)):
        rows = curve[curve["condition"] == condition]
        mean = rows.groupby("scale")["auc"].mean()
        colour = f"C{k}"
        ax.plot(mean.index, mean.values, "-o", color=colour, label=label(condition))
        ax.scatter(rows["scale"], rows["auc"], color=colour, s=10, alpha=0.5)
    ax.axhline(THRESHOLD, color="grey", lw=0.8, ls="--")
    ax.axhline(0.5, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("planted Duchenne difference (1 = the literature's size)")
    ax.set_ylabel("experiment 1, psych nested AUC")
    ax.set_ylim(0, 1.02)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def tests_of(out: Path, permutations: int, cores: int) -> pd.DataFrame:
    """Per kept pipeline point: the thesis's per-subject selection's mean AUC, and the
    nested selection's permutation null (``permutations`` within-subject shuffles),
    computed once and kept beside the point (``tests_<N>.csv``)."""
    config = load_config()
    rows = []
    for keep in sorted(out.glob("points/*/pipeline")):
        kept = keep / f"tests_{permutations}.csv"
        if not kept.is_file():
            smiles, bvectors = read_model(keep)
            nested = psych_permutations(smiles, bvectors, config, range(1, permutations + 1), cores)
            per_subject = psych_permutations(smiles, bvectors, config, [], cores, "per_subject")
            null = nested.null
            pd.DataFrame(
                [
                    {
                        "nested_auc": nested.observed,
                        "per_subject_auc": per_subject.observed,
                        "permutations": len(null),
                        "null_mean": float(null.mean()) if len(null) else np.nan,
                        "null_p95": float(np.percentile(null, 95)) if len(null) else np.nan,
                        "p": nested.p if len(null) else np.nan,
                    }
                ]
            ).to_csv(kept, index=False)
        scale, seed = keep.parent.name.split("-seed")
        rows.append({"scale": float(scale), "seed": int(seed), **pd.read_csv(kept).iloc[0]})
    return pd.DataFrame(rows)


def report(out: Path, permutations: int, cores: int) -> None:
    curve = collect(out)
    if curve.empty:
        raise SystemExit(f"{out}: no points kept yet")
    curve.to_csv(out / "curve.csv", index=False)
    print("| scale | seed | condition | mean AUC | mean accuracy | AUC per subject | minutes |")
    print("|---|---|---|---|---|---|---|")
    for r in curve.sort_values(["condition", "scale", "seed"]).itertuples():
        print(
            f"| {r.scale:g} | {r.seed} | {r.condition} | {r.auc:.3f} | {r.accuracy:.3f} "
            f"| {r.subjects} | {r.minutes:.1f} |"
        )
    scales = sorted(curve["scale"].unique())
    means = curve.groupby(["condition", "scale"])["auc"].agg(["mean", "count"]).reset_index()
    print("\n| condition | " + " | ".join(f"{s:g}" for s in scales) + " | minimum detectable |")
    print("|---|" + "---|" * (len(scales) + 1))
    mde = {}
    for condition in kept_conditions(curve):
        rows = means[means["condition"] == condition]
        mde[condition] = minimum_detectable(rows["scale"].to_numpy(), rows["mean"].to_numpy())
        cells = {r.scale: f"{r.mean:.3f} ({r.count})" for r in rows.itertuples()}
        print(
            f"| {condition} | {' | '.join(cells.get(s, '-') for s in scales)} "
            f"| {mde[condition]:.2f} |"
        )
    for ceiling in (c for c in mde if c.startswith("ceiling") and "pipeline" in mde):
        ratio = mde["pipeline"] / mde[ceiling]
        print(f"\nminimum detectable effect, pipeline / {ceiling}: {ratio:.2f}")
    tests = tests_of(out, permutations, cores)
    if not tests.empty:
        print("\n| scale | seed | nested AUC | p (permutations) | null mean, 95th pct "
              "| per-subject selection AUC |")  # fmt: skip
        print("|---|---|---|---|---|---|")
        for r in tests.sort_values(["scale", "seed"]).itertuples():
            print(
                f"| {r.scale:g} | {r.seed} | {r.nested_auc:.3f} "
                f"| {r.p:.3f} ({int(r.permutations)}) "
                f"| {r.null_mean:.3f}, {r.null_p95:.3f} | {r.per_subject_auc:.3f} |"
            )
    figure(curve, out / "exp1_sensitivity.png")
    print(f"\nfigure: {out / 'exp1_sensitivity.png'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("mode", choices=("run", "report"))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--scales", type=float, nargs="+", default=[0, 0.25, 0.5, 0.75, 1, 1.5, 2])
    parser.add_argument("--seeds", type=int, nargs="+", default=[3, 4])
    parser.add_argument("--conditions", nargs="+", choices=CONDITIONS, default=list(CONDITIONS))
    parser.add_argument("--texture", type=int, default=TEXTURE_SIZE)
    parser.add_argument("--permutations", type=int, default=100)
    parser.add_argument("--cores", type=int, default=os.cpu_count() or 2)
    args = parser.parse_args()
    out = args.out.resolve()
    if args.mode == "report":
        report(out, args.permutations, args.cores)
        return
    for scale in args.scales:
        for seed in args.seeds:
            print(f"scale {scale:g}, seed {seed}", flush=True)
            for condition in args.conditions:
                if condition == "ceiling":
                    run_ceiling(out, scale, seed, args.cores, args.texture)
                else:
                    run_workflow(out, scale, seed, condition, args.cores)
            if set(args.conditions) & set(WORKFLOW_SETTINGS):
                clean_up(scale, seed)


if __name__ == "__main__":
    main()
