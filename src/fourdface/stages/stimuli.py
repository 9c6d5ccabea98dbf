"""File-to-file entry points of ``workflow/rules/study.smk`` that render the stimulus
videos the perceptual studies need beyond experiment 2's psych smiles (thesis 7.5, 7.8).

Videos (under ``results/videos/<dataset>/``)
    ``interactions/<bc_smile>_amplitude<L>.mp4``
        Experiment 2, convo (7.5): the frontchannel smile (its original polynomial fit)
        on the left, the backchannel smile at amplitude ``L`` % on the right, the
        interaction's offset kept; each side unprojected from its own sequence's AAM.
    ``predicted/<smile>_original_predicted.mp4``
        Experiment 4 (7.8): psych, the original smile (its polynomial fit) beside the
        predicted one (imputed from the other smiles); convo, the original interaction
        (frontchannel beside the original backchannel) above the predicted one
        (frontchannel beside the backchannel predicted from it); all from the
        all-sequences AAM.
    ``examples/realistic.mp4``, ``examples/unrealistic.mp4``
        The examples shown before the task (7.5), not among the rated videos: the first
        smile (convo: interaction) as captured (its registered frames) and at an
        amplitude beyond the rated ones (``study.example_amplitude``).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import FourDFaceError
from fourdface.experiments.exp3 import build_coupled_model, build_one_sided_model
from fourdface.experiments.exp4 import predicted_vs_original
from fourdface.experiments.features import smile_curves
from fourdface.experiments.smiles import interaction_smiles
from fourdface.io.aam import read_aam
from fourdface.io.bvectors import read_bvectors
from fourdface.io.registered import RegisteredFrames, registered_frame_paths
from fourdface.io.smiles import read_interactions, read_smile_table
from fourdface.model.aam import AAM
from fourdface.model.curves import unfeature
from fourdface.model.manipulate import amplitude_levels
from fourdface.model.procrustes import similarity_to
from fourdface.render.scene import Camera, SceneRenderer
from fourdface.render.video import render_frames, side_by_side, write_video
from fourdface.utm.render import dilate

log = logging.getLogger(__name__)

PathLike = str | Path
Frames = npt.NDArray[np.uint8]
"""``(F, h, w, 3) uint8`` rendered frames."""

STIMULUS_PANEL_PX = 256
"""Side of each face in the composite stimuli, pixels (two side by side: the 512-pixel
width of experiment 2's psych videos)."""
EXAMPLE_AMPLITUDE = 300.0
"""Amplitude of the unrealistic example, % (beyond the rated levels: 7.5 found 170 %
already rated below the scale's midpoint)."""


def _fitted(B: npt.NDArray[np.float64], degree: int, n_pcs: int) -> npt.NDArray[np.float64]:
    """A smile's b-vectors with its first ``n_pcs`` curves replaced by their polynomial
    fit (amplitude 100 %, the "original" of 7.5 and 7.8)."""
    return amplitude_levels(B, degree, n_pcs, [100.0])[100.0]


def _with_rest(curves: npt.NDArray[np.float64], B: npt.NDArray[np.float64]) -> np.ndarray:
    """``(n, n_pcs)`` curves completed to full b-vectors by the modes after them at their
    mean over the original ``B`` (the sequence's identity, which the curves do not model)."""
    rest = B[:, curves.shape[1] :].mean(axis=0)
    return np.hstack([curves, np.broadcast_to(rest, (len(curves), len(rest)))])


def render_bvectors(
    model: AAM, sequences: Sequence[npt.ArrayLike], size: tuple[int, int]
) -> list[Frames]:
    """Render b-vector sequences of one AAM with one camera framing them all.

    Parameters
    ----------
    model
        The AAM.
    sequences
        ``(F_i, K)`` b-vectors each.
    size
        ``(width, height)`` of every frame, pixels (even).

    Returns
    -------
    list of numpy.ndarray
        ``(F_i, h, w, 3) uint8`` per sequence.
    """
    meshes = []
    for B in sequences:
        vertices, maps = model.unproject(np.atleast_2d(np.asarray(B, dtype=np.float64)))
        meshes.append((vertices, np.stack([dilate(m, model.valid, 3) for m in maps])))
    camera = Camera.fit(np.concatenate([v for v, _ in meshes]), size)
    with SceneRenderer(model.faces, model.uv, camera) as renderer:
        return [np.stack(list(render_frames(renderer, v, t))) for v, t in meshes]


def render_registered(
    model: AAM, registered: Sequence[PathLike], frames: Sequence[int], size: tuple[int, int]
) -> Frames:
    """The registered (captured) frames ``frames`` of a sequence, aligned to the AAM's
    reference by a similarity transform and rendered with a camera framing them."""
    wanted = {int(f) for f in frames}
    source = RegisteredFrames(
        [(npz, png) for f, npz, png in registered_frame_paths(registered) if f in wanted]
    )
    if len(source) == 0:
        raise FourDFaceError(f"no registered frame of {sorted(wanted)[:3]}... in {registered[0]}")
    shapes = np.concatenate(list(source.shapes()))
    aligned = np.stack([similarity_to(s, model.reference).apply(s) for s in shapes])
    textures = np.concatenate(list(source.textures()))
    camera = Camera.fit(aligned, size)
    with SceneRenderer(model.faces, model.uv, camera) as renderer:
        return np.stack(list(render_frames(renderer, aligned, textures)))


def _sequence_aam(
    models: Mapping[str, PathLike], bvectors: Mapping[str, PathLike], sequence: str
) -> tuple[AAM, dict]:
    if sequence not in models or sequence not in bvectors:
        raise FourDFaceError(f"no per-sequence AAM of sequence {sequence} among the inputs")
    return read_aam(models[sequence]), read_bvectors(bvectors[sequence])


def interaction_videos(
    smiles_csv: PathLike,
    interactions_csv: PathLike,
    models: Mapping[str, PathLike],
    bvectors: Mapping[str, PathLike],
    out_dir: PathLike,
    *,
    levels: Sequence[float],
    degree: int,
    n_pcs: int,
    fps: float,
    panel: int = STIMULUS_PANEL_PX,
) -> pd.DataFrame:
    """Experiment 2's convo stimuli (7.5): per interaction and amplitude level, the
    frontchannel (original fit) beside the modified backchannel, offset kept.

    Parameters
    ----------
    smiles_csv, interactions_csv
        The convo smile and interaction tables.
    models, bvectors
        Per-sequence AAMs and b-vectors (rule ``aam_per_sequence``), by sequence name.
    out_dir
        Folder for ``<bc_smile>_amplitude<L>.mp4``.
    levels, degree, n_pcs
        Config ``exp2`` (a short smile is fitted at its frame count less one).
    fps
        Capture rate.
    panel
        Side of each half, pixels (even).

    Returns
    -------
    pandas.DataFrame
        One row per video: ``interaction, bc_smile, level, path, frames``.
    """
    smiles = read_smile_table(smiles_csv)
    pairs = read_interactions(interactions_csv)
    by_id = interaction_smiles(smiles, pairs).set_index("smile")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for pair in pairs.itertuples(index=False):
        fc, bc = by_id.loc[[pair.fc_smile]].reset_index(), by_id.loc[[pair.bc_smile]].reset_index()
        fc_model, fc_table = _sequence_aam(models, bvectors, pair.fc_sequence)
        (fc_B,) = smile_curves(fc, fc_table, source=str(bvectors[pair.fc_sequence]))
        (front,) = render_bvectors(fc_model, [_fitted(fc_B, degree, n_pcs)], (panel, panel))
        bc_model, bc_table = _sequence_aam(models, bvectors, pair.bc_sequence)
        (bc_B,) = smile_curves(bc, bc_table, source=str(bvectors[pair.bc_sequence]))
        modified = amplitude_levels(bc_B, degree, n_pcs, list(levels))
        backs = render_bvectors(bc_model, list(modified.values()), (panel, panel))
        for level, back in zip(modified, backs, strict=True):
            path = out / f"{pair.bc_smile}_amplitude{level:g}.mp4"
            n = write_video(path, side_by_side(front, back, int(pair.offset)), fps)
            rows.append(
                {
                    "interaction": pair.interaction,
                    "bc_smile": pair.bc_smile,
                    "level": level,
                    "path": path,
                    "frames": n,
                }
            )
    return pd.DataFrame(rows)


def predicted_videos(
    dataset: str,
    smiles_csv: PathLike,
    model_path: PathLike,
    bvectors_path: PathLike,
    out_dir: PathLike,
    *,
    exp4: Mapping,
    imputation: str,
    fps: float,
    panel: int = STIMULUS_PANEL_PX,
    interactions_csv: PathLike | None = None,
) -> pd.DataFrame:
    """Experiment 4's stimuli (7.8): the original beside the predicted sequence.

    Psych: every validated smile's polynomial fit (degree ``exp4.psych_degree``, the first
    ``exp4.n_pcs`` PCs) and its fit imputed PC by PC from the other smiles (k
    ``exp4.k``), side by side. Convo: per interaction, the original interaction
    (frontchannel fit beside backchannel fit, offset kept) above the predicted one (the
    backchannel predicted from the frontchannel by the coupled model, degree
    ``exp4.convo_degree``). The modes after the fitted PCs keep the original smile's
    mean. All from the all-sequences AAM; the original's frame count and normalisation
    are kept (they are not imputed, 7.6).

    Returns
    -------
    pandas.DataFrame
        One row per video: ``smile`` (convo: the backchannel), ``path``, ``frames``.
    """
    smiles = read_smile_table(smiles_csv)
    smiles = smiles[smiles["dataset"] == dataset]
    table = read_bvectors(bvectors_path)
    model = read_aam(model_path)
    n_pcs, k = int(exp4["n_pcs"]), int(exp4["k"])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = (panel, panel)
    rows = []
    if dataset == "psych":
        degree = int(exp4["psych_degree"])
        one_sided = build_one_sided_model(
            smiles, table, degree=degree, n_pcs=n_pcs, source=str(bvectors_path)
        )
        _, predicted = predicted_vs_original(
            one_sided, "psych", smiles, k=k, imputation=imputation, dataset=dataset
        )
        original = one_sided.side("FC")
        by_id = smiles.set_index("smile")
        for i, smile in enumerate(one_sided.pairs["smile"]):
            (B,) = smile_curves(by_id.loc[[smile]].reset_index(), table, source=str(bvectors_path))
            pair = [_with_rest(unfeature(f, degree), B) for f in (original[i], predicted[i])]
            left, right = render_bvectors(model, pair, size)
            path = out / f"{smile}_original_predicted.mp4"
            rows.append(
                {
                    "smile": smile,
                    "path": path,
                    "frames": write_video(path, side_by_side(left, right, 0), fps),
                }
            )
        return pd.DataFrame(rows)
    if interactions_csv is None:
        raise FourDFaceError("convo's predicted videos need the interaction table")
    pairs = read_interactions(interactions_csv)
    convo = interaction_smiles(smiles, pairs)
    degree = int(exp4["convo_degree"])
    coupled = build_coupled_model(
        convo, pairs, table, degree=degree, n_pcs=n_pcs, source=str(bvectors_path)
    )
    _, predicted = predicted_vs_original(coupled, "BC", convo, k=k, imputation=imputation)
    fc_features, bc_features = coupled.side("FC"), coupled.side("BC")
    by_id = convo.set_index("smile")
    for i, pair in enumerate(coupled.pairs.itertuples(index=False)):
        fc_B, bc_B = smile_curves(
            by_id.loc[[pair.fc_smile, pair.bc_smile]].reset_index(),
            table,
            source=str(bvectors_path),
        )
        front = _with_rest(unfeature(fc_features[i], degree), fc_B)
        backs = [_with_rest(unfeature(f, degree), bc_B) for f in (bc_features[i], predicted[i])]
        fc, bc, bc_predicted = render_bvectors(model, [front, *backs], size)
        offset = int(pair.offset)
        frames = (
            np.concatenate([a, b], axis=0)
            for a, b in zip(
                side_by_side(fc, bc, offset), side_by_side(fc, bc_predicted, offset), strict=True
            )
        )
        path = out / f"{pair.bc_smile}_original_predicted.mp4"
        rows.append(
            {"smile": pair.bc_smile, "path": path, "frames": write_video(path, frames, fps)}
        )
    return pd.DataFrame(rows)


def study_examples(
    dataset: str,
    smiles_csv: PathLike,
    models: Mapping[str, PathLike],
    bvectors: Mapping[str, PathLike],
    registered: Mapping[str, Sequence[PathLike]],
    realistic: PathLike,
    unrealistic: PathLike,
    *,
    degree: int,
    n_pcs: int,
    fps: float,
    amplitude: float = EXAMPLE_AMPLITUDE,
    panel: int = STIMULUS_PANEL_PX,
    interactions_csv: PathLike | None = None,
) -> None:
    """The examples shown before the task (7.5): the data set's first smile (convo: its
    first interaction) as captured, its registered frames rendered (realistic), and with
    its first ``n_pcs`` curves at ``amplitude`` %, beyond the rated levels (unrealistic).

    Parameters
    ----------
    models, bvectors, registered
        Per-sequence AAMs, b-vectors and registered chunk folders, by sequence name.
    realistic, unrealistic
        The two MP4s to write.
    """
    smiles = read_smile_table(smiles_csv)
    smiles = smiles[(smiles["dataset"] == dataset) & smiles["validated"].astype(bool)]
    size = (panel, panel)

    def both(row: pd.Series) -> tuple[Frames, Frames]:
        model, table = _sequence_aam(models, bvectors, row["sequence"])
        frames, _ = table[(dataset, row["sequence"])]
        inside = frames[(frames >= row["start"]) & (frames < row["stop"])]
        (B,) = smile_curves(pd.DataFrame([row]), table, source=str(bvectors[row["sequence"]]))
        captured = render_registered(model, registered[row["sequence"]], inside, size)
        (extreme,) = render_bvectors(
            model, [amplitude_levels(B, degree, n_pcs, [amplitude])[amplitude]], size
        )
        return captured, extreme

    if dataset == "psych":
        if smiles.empty:
            raise FourDFaceError(f"{smiles_csv}: no validated psych smile for the examples")
        captured, extreme = both(smiles.iloc[0])
        write_video(realistic, captured, fps)
        write_video(unrealistic, extreme, fps)
        return
    if interactions_csv is None:
        raise FourDFaceError("convo's examples need the interaction table")
    pair = read_interactions(interactions_csv).iloc[0]
    (fc_real, _), (bc_real, bc_extreme) = (
        both(smiles[smiles["smile"] == name].iloc[0])
        for name in (pair["fc_smile"], pair["bc_smile"])
    )
    offset = int(pair["offset"])
    write_video(realistic, side_by_side(fc_real, bc_real, offset), fps)
    write_video(unrealistic, side_by_side(fc_real, bc_extreme, offset), fps)
