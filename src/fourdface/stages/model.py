"""File-to-file entry points of ``workflow/rules/model.smk`` (thesis 6.3, 6.5.1, ch. 7): the
AAM of registered frames read from the work tree (``frame_NNNNN.npz`` + ``.png`` per frame
of a registered chunk folder), the b-vectors of the frames of some smiles, and experiment
2's stimulus videos of a sequence."""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.config import AamSettings
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.experiments.params import Exp2Params
from fourdface.experiments.smiles import smile_frames
from fourdface.io.aam import read_aam, write_aam
from fourdface.io.bvectors import read_bvectors, write_bvectors
from fourdface.io.mask import read_coverage
from fourdface.io.obj import read_obj
from fourdface.io.registered import RegisteredFrames, read_map, registered_frame_paths
from fourdface.io.rows import RowFiles
from fourdface.io.smiles import read_smile_table
from fourdface.io.texture import write_texture
from fourdface.model.aam import AAM
from fourdface.model.manipulate import amplitude_levels
from fourdface.model.procrustes import similarity_to
from fourdface.register.texture import mask_coverage
from fourdface.render.scene import Camera, SceneRenderer
from fourdface.render.video import render_frames, write_video
from fourdface.utm.render import dilate

log = logging.getLogger("fourdface.stages.model")


def _chunk_key(folder: Path) -> tuple[str, str]:
    """``(dataset, sequence)`` of a chunk folder ``.../{dataset}/{sequence}/{chunk}``."""
    return folder.parent.parent.name, folder.parent.name


def smile_frame_paths(
    registered: Sequence[str | Path], smiles: pd.DataFrame
) -> dict[tuple[str, str], list[tuple[int, Path, Path]]]:
    """The registered frames inside each sequence's smiles (start <= frame < stop).

    Parameters
    ----------
    registered
        Chunk folders ``register/{dataset}/{sequence}/{chunk}`` (with ``qc.csv``).
    smiles
        Smile table rows (columns ``dataset, sequence, start, stop``).

    Returns
    -------
    dict
        ``(dataset, sequence) -> [(frame, npz, png), ...]`` by frame, each frame once even
        where smiles overlap; sequences without a smile are left out. Smile frames whose
        registration failed are missing here and counted in the log.
    """
    folders: dict[tuple[str, str], list[Path]] = {}
    for folder in map(Path, registered):
        folders.setdefault(_chunk_key(folder), []).append(folder)
    out = {}
    for (dataset, sequence), rows in smiles.groupby(["dataset", "sequence"], sort=False):
        key = (str(dataset), str(sequence))
        wanted = smile_frames(rows)
        if key not in folders:
            raise FourDFaceError(f"smiles of {dataset}/{sequence} but no registered chunk of it")
        frames = [p for p in registered_frame_paths(folders[key]) if p[0] in wanted]
        if len(frames) < len(wanted):
            log.warning(
                "%s/%s: %d of %d smile frames have no registered frame (failed registration)",
                dataset,
                sequence,
                len(wanted) - len(frames),
                len(wanted),
            )
        out[key] = frames
    return out


def mask_texture_coverage(mask_obj: str | Path, size: int) -> npt.NDArray[np.bool_]:
    """Valid texels of the registered texture maps: the mask's ``<stem>_coverage.png`` saved
    by registration when present, else the texels the registration's warp covers
    (:func:`~fourdface.register.texture.mask_coverage`)."""
    saved = read_coverage(mask_obj, size)
    if saved is not None:
        return saved
    mesh = read_obj(mask_obj, load_texture=False)
    uv = mesh.vertex_uv()
    if uv is None:
        raise CaptureFormatError(mask_obj, "the mask needs one uv per vertex")
    return mask_coverage(uv, mesh.faces, size)


def build_smile_aam(
    registered: Sequence[str | Path],
    smiles: pd.DataFrame,
    mask_obj: str | Path,
    *,
    train: Callable[[pd.DataFrame], pd.Series],
    energy: float,
    project: Callable[[pd.DataFrame], pd.Series] | None = None,
    seed: int = 0,
) -> tuple[AAM, dict[tuple[str, str], tuple[np.ndarray, np.ndarray]], int]:
    """Build an AAM from the smile frames of some smiles and project others (ch. 7).

    Parameters
    ----------
    registered
        Registered chunk folders of every sequence involved.
    smiles
        The data set's smile table.
    mask_obj
        The registration mask OBJ (its topology, uv layout and texture coverage).
    train
        Selects the smiles whose frames train the model (e.g. all subjects but one).
    energy
        ``aam.energy``.
    project
        Selects the smiles whose frames get b-vectors (default: every smile).
    seed
        Seed of the randomized SVDs.

    Returns
    -------
    tuple
        The model, the b-vector table ``(dataset, sequence) -> (frames, B)`` for
        :func:`write_bvectors`, and the number of training frames. Training frames keep
        the b-vectors the build computed (equal to :meth:`AAM.project` of them to float32
        precision); only the other frames are read again and projected.
    """
    training = smile_frame_paths(registered, smiles[train(smiles)])
    paths = [(npz, png) for frames in training.values() for _, npz, png in frames]
    if len(paths) < 2:
        raise FourDFaceError(f"only {len(paths)} registered smile frames to build an AAM from")
    size = read_map(paths[0][1]).shape[0]
    mesh = read_obj(mask_obj, load_texture=False)
    with tempfile.TemporaryDirectory(prefix="fourdface-aam-") as tmp:
        model, b_train = AAM.build(
            RegisteredFrames(paths),
            energy=energy,
            valid=mask_texture_coverage(mask_obj, size),
            faces=mesh.faces,
            uv=mesh.vertex_uv(),
            seed=seed,
            cache=RowFiles(tmp),
        )
    trained = {npz: b for (npz, _), b in zip(paths, b_train, strict=True)}
    chosen = smiles if project is None else smiles[project(smiles)]
    table = {}
    for key, frames in smile_frame_paths(registered, chosen).items():
        # training frames have their b-vectors from the build; only the others are read
        new = [(npz, png) for _, npz, png in frames if npz not in trained]
        projected = iter(model.project_frames(RegisteredFrames(new)))
        table[key] = (
            np.array([f for f, _, _ in frames], dtype=np.int64),
            np.array(
                [trained[npz] if npz in trained else next(projected) for _, npz, _ in frames]
            ).reshape(len(frames), model.n_params),
        )
        log.info("b-vectors of %s/%s: %d frames (%d projected)", *key, len(frames), len(new))
    return model, table, len(paths)


@dataclass(frozen=True)
class SmileModel:
    """Which smiles an AAM of rule ``aam`` is built from and projects (``{model}``,
    ``{scope}`` of :data:`fourdface.layout.AAM`).

    Attributes
    ----------
    dataset
        ``psych`` or ``convo``.
    held_out
        ``without_<subject>``: the subject whose smiles are left out of the training and
        only projected (experiment 1); None otherwise.
    sequence
        ``per_sequence/<sequence>``: the one sequence whose smiles train and are
        projected (experiment 2's stimuli); None otherwise.
    """

    dataset: str
    held_out: str | None = None
    sequence: str | None = None

    @classmethod
    def from_name(cls, dataset: str, model: str, scope: str = "") -> SmileModel:
        """From the ``{model}`` and ``{scope}`` wildcards: ``all``, ``without_<subject>``,
        or a sequence with ``scope`` ``per_sequence/``."""
        if scope:
            if scope.strip("/") != "per_sequence":
                raise FourDFaceError(f"AAM scope must be '' or 'per_sequence/', got {scope!r}")
            return cls(dataset, sequence=model)
        if model == "all":
            return cls(dataset)
        if model.startswith("without_") and len(model) > len("without_"):
            return cls(dataset, held_out=model.removeprefix("without_"))
        raise FourDFaceError(
            f"AAM model must be 'all' or 'without_<subject>' (or a sequence with scope "
            f"'per_sequence/'), got {model!r}"
        )

    def smiles(self, table: pd.DataFrame) -> pd.DataFrame:
        """The rows of a smile table the model concerns: its data set's (its sequence's)."""
        table = table[table["dataset"] == self.dataset]
        if self.sequence is not None:
            table = table[table["sequence"] == self.sequence]
        return table

    def trains(self, smiles: pd.DataFrame) -> pd.Series:
        """Whether each smile trains the model (every one but the held-out subject's)."""
        return smiles["subject"] != self.held_out


def aam(
    registered: Sequence[str | Path],
    smiles_csv: str | Path,
    mask_obj: str | Path,
    which: SmileModel,
    model_out: str | Path,
    bvectors_out: str | Path,
    *,
    settings: AamSettings,
    seed: int = 0,
) -> AAM:
    """Rule ``aam``: the AAM ``which`` of the smile frames (:func:`build_smile_aam`) and the
    b-vectors of the smiles it concerns, written to ``model_out`` (:meth:`AAM.save`) and
    ``bvectors_out`` (:func:`~fourdface.io.bvectors.write_bvectors`)."""
    model, table, n_train = build_smile_aam(
        registered,
        which.smiles(read_smile_table(smiles_csv)),
        mask_obj,
        train=which.trains,
        energy=settings.energy,
        seed=seed,
    )
    write_aam(model_out, model)
    write_bvectors(bvectors_out, table)
    log.info("AAM of %d frames: %d b-vector values", n_train, model.n_params)
    return model


def build_registered_aam(
    chunk_dirs: Sequence[str | Path],
    mask_obj: str | Path,
    *,
    energy: float,
    seed: int = 0,
) -> tuple[AAM, dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]]:
    """An AAM of every registered frame of some chunk folders, and their b-vectors.

    Parameters
    ----------
    chunk_dirs
        Folders ``.../{dataset}/{sequence}/{chunk}`` with ``qc.csv``.
    mask_obj
        The registration mask OBJ.
    energy
        Share of the variance each PCA keeps.
    seed
        Seed of the randomized SVDs.

    Returns
    -------
    tuple
        The model and ``(dataset, sequence) -> (frames, B)``.
    """
    folders: dict[tuple[str, str], list[Path]] = {}
    for folder in map(Path, chunk_dirs):
        folders.setdefault(_chunk_key(folder), []).append(folder)
    rows = [
        {"dataset": d, "sequence": s, "start": f, "stop": f + 1}
        for (d, s), dirs in folders.items()
        for f, _, _ in registered_frame_paths(dirs)
    ]
    smiles = pd.DataFrame(rows, columns=["dataset", "sequence", "start", "stop"])
    model, table, _ = build_smile_aam(
        chunk_dirs, smiles, mask_obj, train=lambda s: s["start"] >= 0, energy=energy, seed=seed
    )
    return model, table


def amplitude_videos(
    model_path: str | Path,
    bvectors_path: str | Path,
    registered: Iterable[str | Path],
    registered_video: str | Path,
    level_videos: list[str | Path],
    stills: str | Path,
    *,
    exp2: Exp2Params,
    fps: float,
    size: tuple[int, int] = (512, 512),
) -> dict[float, int]:
    """Rule ``amplitude_videos``: experiment 2's stimuli of one sequence (6.5.1, 7.5,
    Fig. 6.12).

    The sequence's smile frames, rendered as registered, and its smile at every amplitude
    level: the polynomial fit of its first ``n_pcs`` b-vector curves (no normalisation)
    scaled with the start aligned, unprojected from the sequence's own AAM; all with one
    fixed camera and light. The stills image shows the peak frame (PC 1's largest
    deviation from the start, the same frame at every level) of each level side by side.

    Parameters
    ----------
    model_path, bvectors_path
        The sequence's own AAM and b-vectors (rule ``aam``, ``per_sequence/``).
    registered
        The sequence's registered chunk folders.
    registered_video, level_videos, stills
        Outputs: one MP4, one MP4 per level (same order as ``exp2.amplitudes``), one PNG.
    exp2
        Amplitude levels (%), polynomial degree, PCs fitted.
    fps
        Capture rate.
    size
        ``(width, height)`` of the videos, pixels.

    Returns
    -------
    dict
        ``level -> frames written``.
    """
    levels, degree, n_pcs = list(exp2.amplitudes), exp2.degree, exp2.n_pcs
    if len(level_videos) != len(levels):
        raise FourDFaceError(f"{len(levels)} amplitude levels but {len(level_videos)} videos")
    model = read_aam(model_path)
    table = read_bvectors(bvectors_path)
    if len(table) != 1:
        raise FourDFaceError(f"{bvectors_path}: expected one sequence, got {len(table)}")
    (frames, B), *_ = table.values()
    synthesised = amplitude_levels(B, degree, n_pcs, list(levels))
    meshes = {}
    for level, b in synthesised.items():
        vertices, maps = model.unproject(b)
        meshes[level] = (vertices, np.stack([dilate(m, model.valid, 3) for m in maps]))
    wanted = set(frames.tolist())
    source = RegisteredFrames(
        [(npz, png) for f, npz, png in registered_frame_paths(registered) if f in wanted]
    )
    shapes = np.concatenate(list(source.shapes()))
    aligned = np.stack([similarity_to(s, model.reference).apply(s) for s in shapes])
    everything = np.concatenate([aligned, *(v for v, _ in meshes.values())])
    camera = Camera.fit(everything, size)
    written = {}
    with SceneRenderer(model.faces, model.uv, camera) as renderer:
        textures = (t for block in source.textures() for t in block)
        write_video(registered_video, render_frames(renderer, aligned, textures), fps)
        curve = synthesised[levels[0]][:, 0]
        peak = int(np.argmax(np.abs(curve - curve[0])))
        still = []
        for level, path in zip(levels, level_videos, strict=True):
            vertices, maps = meshes[level]
            written[level] = write_video(
                path, render_frames(renderer, vertices, maps), fps, n_frames=len(vertices)
            )
            still.append(renderer.render(vertices[peak], maps[peak]))
    write_texture(stills, np.concatenate(still, axis=1))
    log.info("peak frame %d (of %d) at levels %s", peak, len(B), levels)
    return written
