"""File-to-file entry points of ``workflow/rules/model.smk`` (thesis 6.3, ch. 7): the AAM
of registered frames read from the work tree (``frame_NNNNN.npz`` + ``.png`` per frame of
a registered chunk folder) and the b-vectors of the frames of some smiles."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.obj import read_obj
from fourdface.model.aam import AAM, BLOCK
from fourdface.register import registered_frame_paths
from fourdface.register.texture import mask_coverage

log = logging.getLogger("fourdface.stages.model")


class RegisteredFrames:
    """Registered frames on disk: ``frame_NNNNN.npz`` (key ``vertices``) + ``frame_NNNNN.png``.

    Parameters
    ----------
    paths
        ``(npz, png)`` per frame, in the order the model lists them.
    """

    def __init__(self, paths: Sequence[tuple[str | Path, str | Path]]) -> None:
        self.paths = [(Path(a), Path(b)) for a, b in paths]

    def __len__(self) -> int:
        return len(self.paths)

    def shapes(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.float32]]:
        for i in range(0, len(self), block):
            yield np.stack([read_shape(p) for p, _ in self.paths[i : i + block]])

    def textures(self, block: int = BLOCK) -> Iterator[npt.NDArray[np.uint8]]:
        for i in range(0, len(self), block):
            yield np.stack([read_map(p) for _, p in self.paths[i : i + block]])


def read_shape(path: Path) -> npt.NDArray[np.float32]:
    """The ``(n, 3) float32`` vertices of a registered frame's NPZ file."""
    try:
        with np.load(path) as data:
            vertices = np.asarray(data["vertices"], dtype=np.float32)
    except (OSError, ValueError, KeyError) as exc:
        raise CaptureFormatError(
            path, f"not a registered frame NPZ with 'vertices' ({exc})"
        ) from exc
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise CaptureFormatError(path, f"'vertices' must be (n, 3), got {vertices.shape}")
    return vertices


def read_map(path: Path) -> npt.NDArray[np.uint8]:
    """The ``(s, s, 3) uint8`` RGB registered texture map of a PNG file."""
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise CaptureFormatError(path, "cannot be read as an image")
    return image[..., ::-1]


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
        wanted = set()
        for start, stop in zip(rows["start"].astype(int), rows["stop"].astype(int), strict=False):
            wanted.update(range(start, stop))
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
    mask_obj = Path(mask_obj)
    saved = mask_obj.with_name(f"{mask_obj.stem}_coverage.png")
    if saved.is_file():
        image = cv2.imread(str(saved), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise CaptureFormatError(saved, "cannot be read as an image")
        if image.shape == (size, size):
            return image > 0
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
    model, b_train = AAM.build(
        RegisteredFrames(paths),
        energy=energy,
        valid=mask_texture_coverage(mask_obj, size),
        faces=mesh.faces,
        uv=mesh.vertex_uv(),
        seed=seed,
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
