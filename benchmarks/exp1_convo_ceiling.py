"""Experiment 1's convo condition (FC vs BC) through the generator's exact dense
correspondence: the ceiling of the conversational experiment (issue #35).

    python benchmarks/exp1_convo_ceiling.py --out DIR [--seeds 0 1 2] [--preset default]
        [--points 1500] [--texture 64] [--psych] [--permutations 0] [--cores 2]
    python benchmarks/exp1_convo_ceiling.py --out DIR --report

For each generator seed, at the preset's data set (``load_config(preset=..., overrides=
{"seed": seed})``), the smile table and the interactions are derived from the generator's
own annotations as the workflow derives them: the planned manifest
(:func:`fourdface.synth.plan.plan_manifest`) and each conversation's two ELAN files (rule
``synth_conversation``: :func:`fourdface.stages.synth.synth_conversation`) are written to
a temporary data root and read by the stages of rules ``smile_table`` and
``interactions`` (:mod:`fourdface.stages.experiments`). Every frame of every convo smile
of the table (FC and BC smiles, whether or not they form an interaction: the frames rule
``aam`` trains the convo AAM on and projects, :func:`fourdface.stages.model.build_smile_aam`)
is sampled from the generator at ``--points`` fixed material points and as a
``--texture``-sided map of its shaded albedo, in exact correspondence
(``exp1_signal.material_points``, ``shaded_map``): no capture, cleaning, tracking,
registration or texture-map error. Per held-out subject an AAM of the other subjects'
smile frames (``exp1_signal.aam_bvectors``, the workflow's
:class:`~fourdface.model.aam.AAM`; condition ``ceiling``) and a shape PCA of the exact
shapes alone (``exp1_signal.shape_bvectors``; ``ceiling-shape``, ``--texture 0``'s
analogue) give every smile frame's b-vectors, written and read back as the workflow
writes them (``bvectors_without_<subject>.csv``); experiment 1 classifies the convo
smiles that form interactions (``exp1_psych.read_model``, then ``psych_subjects`` with
``dataset="convo"``: :func:`fourdface.experiments.exp1.classify_dataset`, the preset's
grid and nested selection). ``--psych`` also runs the psych ceiling of the same seed
(``exp1_signal.exact_frames``: condition ``ceiling`` of ``exp1_sensitivity.py``).
``--permutations N`` adds the nested selection's null of each convo condition from ``N``
within-subject FC/BC label shuffles (``exp1_psych.psych_permutations``).

Kept under ``DIR/seed<seed>/``: ``smiles.csv``, ``interactions.csv``, per condition
``<dataset>-<condition>.csv`` (the classification rows of the test subjects) and
``convo-<condition>-null<N>.csv`` (the null's mean AUCs), and ``minutes.csv`` (CPU
minutes of the process per part; with ``--cores 1`` that is all of it, parallel workers
are not counted). Parts already kept are skipped. Prints one Markdown row per seed and
condition. About 2-3 CPU minutes a seed at ``default`` (a permutation: about 1 CPU s).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from exp1_psych import psych_permutations, psych_subjects, read_model, score_cells
from exp1_sensitivity import ceiling_name
from exp1_signal import (
    TEXTURE_SIZE,
    aam_bvectors,
    exact_frames,
    material_points,
    shaded_map,
    shape_bvectors,
    texture_grid,
)

from fourdface.config import load_config, synth_config
from fourdface.io.bvectors import write_bvectors
from fourdface.io.manifest import write_manifest
from fourdface.io.smiles import read_smile_table
from fourdface.stages.experiments import interactions, smile_table
from fourdface.stages.synth import synth_conversation
from fourdface.synth import face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest


def convo_tables(config: dict, folder: Path) -> None:
    """Write the convo ``smiles.csv`` and ``interactions.csv`` of the configuration's
    synthetic data set into ``folder``, from the generator's ELAN files through the
    workflow's stages (rules ``smile_table`` and ``interactions``)."""
    synth = synth_config(config)
    manifest = plan_manifest(synth)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        manifest_path = write_manifest(manifest, root)
        eafs = []
        for conv in sorted({s.conversation for s in manifest.select("convo")}):
            eafs += synth_conversation(
                synth, conv, root / f"{conv}_C1.eaf", root / f"{conv}_C2.eaf"
            )
        smile_table(
            "convo",
            manifest_path,
            eafs,
            folder / "smiles.csv",
            validated_only=config["interactions"]["validated_only"],
        )
        interactions(
            manifest_path,
            folder / "smiles.csv",
            folder / "interactions.csv",
            window_s=config["interactions"]["window_s"],
        )


def convo_frames(
    config: dict, smiles: pd.DataFrame, st: np.ndarray, size: int
) -> tuple[np.ndarray, np.ndarray | None, pd.DataFrame]:
    """The generator's convo smile frames in exact correspondence.

    Every frame inside a smile of ``smiles`` (each once where smiles overlap, by sequence
    and frame, as :func:`fourdface.stages.model.smile_frame_paths` lists them): its
    ``(n_frames, n_points, 3)`` shape at the chart points ``st`` in mm, its
    ``(n_frames, size, size, 3)`` uint8 map (``None`` where ``size`` is 0) and its owners
    (``sequence, subject, frame``).
    """
    synth = synth_config(config)
    by_name = {s.sequence: s for s in plan_manifest(synth).select("convo")}
    grid, _ = texture_grid(size) if size else (None, None)
    shapes, maps, owner = [], [], []
    for sequence, rows in smiles.groupby("sequence", sort=False):
        seq = by_name[str(sequence)]
        wanted = sorted(
            {f for a, b in zip(rows["start"], rows["stop"], strict=True) for f in range(a, b)}
        )
        identity = identity_for(seq.subject, config["seed"])
        track = expression_track(synth, sequence_scenario(synth, seq))
        for i in wanted:
            expression = track.at(i)
            shapes.append(face.surface(identity, st, expression))
            if size:
                maps.append(shaded_map(identity, grid, expression, size))
            owner.append((seq.sequence, seq.subject, i))
    owners = pd.DataFrame(owner, columns=["sequence", "subject", "frame"])
    return np.asarray(shapes), (np.asarray(maps) if size else None), owners


def cpu_minutes(since: float) -> float:
    """CPU minutes of this process (and its finished children) since ``since``."""
    return (_cpu() - since) / 60.0


def _cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def run_seed(
    out: Path,
    seed: int,
    preset: str,
    points: int,
    texture: int,
    psych: bool,
    permutations: int,
    cores: int,
) -> None:
    """Every condition of one seed; keeps its tables under ``out/seed<seed>``."""
    keep = out / f"seed{seed}"
    keep.mkdir(parents=True, exist_ok=True)
    config = load_config(preset=preset, overrides={"seed": seed})
    energy = config["aam"]["energy"]
    st = material_points(points)
    minutes = {}

    def missing(size: int) -> list[Path]:
        name = f"convo-{ceiling_name(size)}"
        wanted = [keep / f"{name}.csv"]
        if permutations:
            wanted.append(keep / f"{name}-null{permutations}.csv")
        return [path for path in wanted if not path.is_file()]

    sizes = [size for size in (texture, 0) if missing(size)]
    if sizes:
        start = _cpu()
        convo_tables(config, keep)
        table = read_smile_table(keep / "smiles.csv")
        shapes, maps, owners = convo_frames(config, table, st, max(sizes))
        minutes["convo frames"] = cpu_minutes(start)
    for size in sizes:
        name = ceiling_name(size)
        start = _cpu()
        if size:
            bvectors = aam_bvectors(shapes, maps, owners, energy, "convo")
        else:
            bvectors = shape_bvectors(shapes, owners, energy, "convo")
        with tempfile.TemporaryDirectory() as tmp:  # the workflow's files, read back
            model = Path(tmp)
            for file in ("smiles.csv", "interactions.csv"):
                (model / file).write_bytes((keep / file).read_bytes())
            for subject, by_sequence in bvectors.items():
                write_bvectors(model / f"bvectors_without_{subject}.csv", by_sequence)
            smiles, read = read_model(model, "convo")
        for path in missing(size):
            if path.name.endswith(f"-null{permutations}.csv"):
                test = psych_permutations(
                    smiles, read, config, range(1, permutations + 1), cores, dataset="convo"
                )
                pd.DataFrame({"permutation": range(1, permutations + 1), "auc": test.null}).to_csv(
                    path, index=False
                )
                minutes[f"convo {name} null ({permutations})"] = cpu_minutes(start)
            else:
                psych_subjects(smiles, read, config, cores, "convo").to_csv(path, index=False)
                minutes[f"convo {name}"] = cpu_minutes(start)
            start = _cpu()
    if psych and not (keep / f"psych-{ceiling_name(texture)}.csv").is_file():
        start = _cpu()
        smiles, shapes, maps, owners = exact_frames(config, st, texture)
        rows = psych_subjects(smiles, aam_bvectors(shapes, maps, owners, energy), config, cores)
        rows.to_csv(keep / f"psych-{ceiling_name(texture)}.csv", index=False)
        minutes[f"psych {ceiling_name(texture)}"] = cpu_minutes(start)
    with (keep / "minutes.csv").open("a") as handle:
        for part, value in minutes.items():
            handle.write(f"{part},{value:.2f}\n")


def null_cells(table: Path, observed: float) -> str:
    """``null mean, 95th pct | p (N)`` of the kept null beside a classification table, the
    one-sided ``(1 + #{null >= observed}) / (1 + N)`` (``- | -`` where none is kept)."""
    nulls = sorted(table.parent.glob(f"{table.stem}-null*.csv"))
    if not nulls:
        return "- | -"
    null = pd.read_csv(nulls[-1])["auc"].to_numpy()
    p = (1 + np.sum(null >= observed)) / (1 + len(null))
    return f"{null.mean():.3f}, {np.percentile(null, 95):.3f} | {p:.3f} ({len(null)})"


def report(out: Path) -> None:
    """One Markdown row per kept seed and condition, then the CPU minutes per part."""
    print(
        "| seed | data set | condition | mean AUC | mean accuracy | AUC per subject "
        "| null mean, 95th pct | p (permutations) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    seeds = sorted(out.glob("seed*"), key=lambda p: int(p.name.removeprefix("seed")))
    for keep in seeds:
        for table in sorted(keep.glob("*-ceiling*.csv")):
            if "-null" in table.stem:
                continue
            dataset, condition = table.stem.split("-", 1)
            rows = pd.read_csv(table)
            print(
                f"| {keep.name.removeprefix('seed')} | {dataset} | {condition} "
                f"| {score_cells(rows)} | {null_cells(table, rows['auc'].mean())} |"
            )
    print("\n| seed | CPU minutes per part |")
    print("|---|---|")
    for keep in seeds:
        if (keep / "minutes.csv").is_file():
            parts = pd.read_csv(keep / "minutes.csv", header=None, names=["part", "minutes"])
            cells = "; ".join(f"{r.part} {r.minutes:.1f}" for r in parts.itertuples())
            print(f"| {keep.name.removeprefix('seed')} | {cells} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--preset", default="default")
    parser.add_argument("--points", type=int, default=1500)
    parser.add_argument("--texture", type=int, default=TEXTURE_SIZE)
    parser.add_argument("--psych", action="store_true")
    parser.add_argument("--permutations", type=int, default=0)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--report", action="store_true", help="only print the kept rows")
    args = parser.parse_args()
    out = args.out.resolve()
    if not args.report:
        for seed in args.seeds:
            start = time.perf_counter()
            run_seed(
                out,
                seed,
                args.preset,
                args.points,
                args.texture,
                args.psych,
                args.permutations,
                args.cores,
            )
            print(f"seed {seed}: {time.perf_counter() - start:.0f} s", flush=True)
    report(out)


if __name__ == "__main__":
    main()
