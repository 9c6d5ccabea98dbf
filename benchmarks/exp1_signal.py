"""How well experiment 1's method separates the smile types from shape alone.

    python benchmarks/exp1_signal.py [--seeds 0 1 2] [--control] [--preset default]
        [--points 1500] [--cores 2]
    python benchmarks/exp1_signal.py --registered WORK [WORK ...] [--cores 2]

Without ``--registered``, for each generator seed, every validated psych smile of the
preset is played on its subject's face and sampled at ``--points`` fixed material points
of the face region (:func:`fourdface.synth.face.surface`): exact correspondences, no
capture noise, defects, cleaning, tracking or registration error, and no texture. With
``--registered``, the shapes are instead a workflow run's registered psych smile frames
(``WORK`` is its ``work/<preset>`` folder, with ``model/psych/smiles.csv`` and
``register/psych``): the capture, cleaning, tracking and registration, but no texture and
no combined model. Either way the frames are aligned to their Procrustes mean as the AAM
aligns them (:func:`fourdface.model.procrustes.generalised_procrustes`), a shape PCA
keeping the AAM's energy (``aam.energy``) is built without each target subject, and
experiment 1 (:func:`fourdface.experiments.exp1.classify_dataset`, the grid and selection
of the preset, or of the run's ``config/config.yaml`` two folders above ``WORK``)
classifies the smiles from their b-vectors. ``--scale`` multiplies the planted difference
(``synth.duchenne.scale``; ``--control`` is ``--scale 0``). Prints one Markdown row per
seed or run: mean AUC and accuracy over the test subjects, and each subject's AUC. About
1-5 minutes each.

The generator's shapes are the ceiling the full pipeline (``benchmarks/exp1_validity.py``)
can reach: if the method cannot tell the types apart there, no tracker or registration
will help. The registered shapes say how much of it survives up to the AAM.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd
from exp1_psych import psych_subjects, score_cells
from sklearn.decomposition import PCA

from fourdface.config import load_config, synth_config
from fourdface.io.registered import read_shape
from fourdface.io.smiles import read_smile_table
from fourdface.model.aam import AAM, ArrayFrames
from fourdface.model.procrustes import generalised_procrustes
from fourdface.stages.model import smile_frame_paths
from fourdface.synth import chart, face, texture
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import Identity, identity_for
from fourdface.synth.plan import SMILE_TYPES, psych_sequences


def material_points(n: int, seed: int = 0) -> np.ndarray:
    """``(n, 2)`` chart points ``(s, t)`` drawn uniformly over the face region."""
    rng = np.random.default_rng(seed)
    st = rng.uniform(-1.0, 1.0, size=(40 * n, 2))
    return st[chart.face_region(st)][:n]


def validated_smiles(config: dict) -> Iterator[tuple]:
    """``(sequence, smile type, identity, expression track)`` of every validated psych
    smile of the configuration's synthetic data set, in manifest order."""
    for seq, smile_type, validated in psych_sequences(synth_config(config)):
        if validated:
            identity = identity_for(seq.subject, config["seed"])
            yield (
                seq,
                smile_type,
                identity,
                expression_track(
                    synth_config(config), sequence_scenario(synth_config(config), seq)
                ),
            )


def exact_shapes(config: dict, st: np.ndarray) -> tuple[pd.DataFrame, np.ndarray, pd.DataFrame]:
    """The generator's psych smiles at the material points ``st``.

    Returns
    -------
    tuple
        The smile table (one row per validated psych smile, the whole capture), the
        ``(n_frames, n_points, 3)`` shapes in mm, and their owners (``sequence, subject,
        frame`` per shape).
    """
    duchenne = {name: d for name, d, _ in SMILE_TYPES}
    rows, shapes, owner = [], [], []
    for seq, smile_type, identity, track in validated_smiles(config):
        shapes += [face.surface(identity, st, track.at(i)) for i in range(seq.n_frames)]
        owner += [(seq.sequence, seq.subject, i) for i in range(seq.n_frames)]
        rows.append(
            {
                "dataset": "psych",
                "sequence": seq.sequence,
                "subject": seq.subject,
                "smile": seq.sequence,
                "start": 0,
                "stop": seq.n_frames,
                "duchenne": duchenne[smile_type],
                "role": "psych",
                "validated": True,
            }
        )
    owners = pd.DataFrame(owner, columns=["sequence", "subject", "frame"])
    return pd.DataFrame(rows), np.asarray(shapes), owners


TEXTURE_SIZE = 64
"""Side of the ceiling's texture maps (the generator's shaded albedo on a regular chart
grid, about 2.5 mm a texel; the generator's albedo costs about 17 us a point, so the
registered maps' 256 would take 35 minutes a data set)."""


def texture_grid(size: int = TEXTURE_SIZE) -> tuple[np.ndarray, np.ndarray]:
    """``(size * size, 2)`` chart points of a regular grid over the face region's bounding
    box (rows top down) and the ``(size, size)`` mask of those inside the region."""
    s = np.linspace(-0.62, 0.62, size)
    t = np.linspace(0.9, -0.75, size)
    st = np.stack(np.meshgrid(s, t), axis=-1).reshape(-1, 2)
    return st, chart.face_region(st).reshape(size, size)


def exact_frames(
    config: dict, st: np.ndarray, size: int = TEXTURE_SIZE
) -> tuple[pd.DataFrame, np.ndarray, np.ndarray, pd.DataFrame]:
    """:func:`exact_shapes` with each frame's texture: ``(n_frames, size, size, 3)`` uint8
    maps of the generator's albedo on :func:`texture_grid` (the frame's expression's:
    crow's feet, lips), shaded by a frontal light as the centre camera's
    (:func:`fourdface.synth.texture.shade` of the posed surface's normals), sRGB-encoded,
    in exact correspondence like the shapes."""
    smiles, shapes, owners = exact_shapes(config, st)
    grid, _ = texture_grid(size)
    maps = np.empty((len(shapes), size, size, 3), dtype=np.uint8)
    k = 0
    for seq, _, identity, track in validated_smiles(config):
        for i in range(seq.n_frames):
            maps[k] = shaded_map(identity, grid, track.at(i), size)
            k += 1
    return smiles, shapes, maps, owners


def shaded_map(
    identity: Identity, grid: np.ndarray, expression: face.Expression, size: int
) -> np.ndarray:
    """One frame's ``(size, size, 3)`` uint8 map of :func:`exact_frames`: the generator's
    albedo at the ``grid`` points (:func:`texture_grid`) shaded by the frontal light,
    sRGB-encoded."""
    shade = texture.shade(_normals(identity, grid, expression), _FRONT)
    rgb = (texture.albedo(identity, grid, expression) * shade[:, None]) ** (1.0 / 2.2)
    return np.round(255.0 * np.clip(rgb, 0.0, 1.0)).reshape(size, size, 3).astype(np.uint8)


_FRONT = np.array([0.0, 0.0, 1.0])
"""Toward the centre camera and its light."""


def _normals(identity: Identity, st: np.ndarray, expression: face.Expression) -> np.ndarray:
    """``(n, 3)`` unit normals of the posed surface at ``st`` (outward: +z on the face)."""
    h = 1e-3
    base = face.surface(identity, st, expression)
    ds = face.surface(identity, st + np.array([h, 0.0]), expression) - base
    dt = face.surface(identity, st + np.array([0.0, h]), expression) - base
    normals = np.cross(ds, dt)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def aam_bvectors(
    shapes: np.ndarray,
    maps: np.ndarray,
    owners: pd.DataFrame,
    energy: float,
    dataset: str = "psych",
) -> dict:
    """Per target subject, the b-vectors of every frame in an AAM (shape, texture and
    combined PCA, :class:`fourdface.model.aam.AAM`, as the workflow builds) of the other
    subjects' frames; as :func:`shape_bvectors` returns them."""
    _, valid = texture_grid(maps.shape[1])
    everything = ArrayFrames(shapes, maps)

    def projected(train: np.ndarray) -> np.ndarray:
        model, _ = AAM.build(ArrayFrames(shapes[train], maps[train]), energy=energy, valid=valid)
        return model.project_frames(everything)

    return _without_each(owners, projected, dataset)


def registered_shapes(work: Path) -> tuple[pd.DataFrame, np.ndarray, pd.DataFrame]:
    """A workflow run's registered psych smile frames, as :func:`exact_shapes` returns them
    (the registered vertices instead of material points)."""
    smiles = read_smile_table(work / "model" / "psych" / "smiles.csv")
    smiles = smiles[smiles["dataset"] == "psych"].reset_index(drop=True)
    chunks = sorted(p for p in (work / "register" / "psych").glob("*/*") if p.is_dir())
    subject_of = dict(zip(smiles["sequence"], smiles["subject"], strict=False))
    shapes, owner = [], []
    for (_, sequence), frames in smile_frame_paths(chunks, smiles).items():
        shapes += [read_shape(npz) for _, npz, _ in frames]
        owner += [(sequence, subject_of[sequence], frame) for frame, _, _ in frames]
    owners = pd.DataFrame(owner, columns=["sequence", "subject", "frame"])
    return smiles, np.asarray(shapes, dtype=np.float64), owners


def shape_bvectors(
    shapes: np.ndarray, owners: pd.DataFrame, energy: float, dataset: str = "psych"
) -> dict:
    """Per target subject, the b-vectors of every frame in a shape PCA without it.

    ``shapes`` ``(n_frames, n_points, 3)`` are aligned by generalised Procrustes; the PCA
    keeps ``energy`` of the variance. Returns ``subject -> {(dataset, sequence): (frames
    (n,), B (n, k))}`` for :func:`~fourdface.experiments.exp1.classify_dataset`.
    """
    alignment = generalised_procrustes(lambda: iter([shapes]))
    X = np.stack([t.apply(s).ravel() for t, s in zip(alignment.transforms, shapes, strict=True)])
    return _without_each(
        owners, lambda train: PCA(energy, svd_solver="full").fit(X[train]).transform(X), dataset
    )


def _without_each(
    owners: pd.DataFrame,
    bvectors_of: Callable[[np.ndarray], np.ndarray],
    dataset: str = "psych",
) -> dict:
    """``subject -> {(dataset, sequence): (frames (n,), B (n, k))}``: every frame's
    b-vectors ``bvectors_of(train)`` of a model trained on the frames ``train`` (a
    boolean mask: every subject but the target)."""
    out = {}
    for subject in sorted(owners["subject"].unique()):
        B = bvectors_of((owners["subject"] != subject).to_numpy())
        out[subject] = {
            (dataset, name): (group["frame"].to_numpy(), B[group.index.to_numpy()])
            for name, group in owners.groupby("sequence")
        }
    return out


def classify_row(
    label: str,
    config: dict,
    smiles: pd.DataFrame,
    shapes: np.ndarray,
    owners: pd.DataFrame,
    cores: int,
    start: float,
) -> str:
    """Experiment 1 on the shape b-vectors of ``shapes``: one Markdown row."""
    bvectors = shape_bvectors(shapes, owners, config["aam"]["energy"])
    subjects = psych_subjects(smiles, bvectors, config, cores)
    return (
        f"| {label} | {config['synth']['duchenne']['scale']} | {score_cells(subjects)} "
        f"| {time.perf_counter() - start:.0f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--control", action="store_true")
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--preset", default="default")
    parser.add_argument("--points", type=int, default=1500)
    parser.add_argument("--registered", type=Path, nargs="+", metavar="WORK")
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    header = "| {} | scale | mean AUC | mean accuracy | AUC per subject | seconds |"
    if args.registered:
        print("# registered shapes of workflow runs")
        print(header.format("run (seed)"))
        print("|---|---|---|---|---|---|")
        for work in args.registered:
            start = time.perf_counter()
            config = load_config(work.resolve().parents[1] / "config" / "config.yaml")
            label = f"{work} ({config['seed']})"
            row = classify_row(label, config, *registered_shapes(work), args.cores, start)
            print(row, flush=True)
        return
    scale = 0.0 if args.control else args.scale
    print(f"# preset {args.preset}, {args.points} material points, scale {scale}")
    print(header.format("seed"))
    print("|---|---|---|---|---|---|")
    st = material_points(args.points)
    for seed in args.seeds:
        start = time.perf_counter()
        config = load_config(preset=args.preset, overrides={"seed": seed})
        config["synth"]["duchenne"]["scale"] = scale
        row = classify_row(str(seed), config, *exact_shapes(config, st), args.cores, start)
        print(row, flush=True)


if __name__ == "__main__":
    main()
