"""File-to-file entry points of the chapter 4 figures (rules ``thesis_figure`` and
``fig4_20_unified_texture_map`` of ``workflow/rules/figures.smk``; their inputs:
:mod:`fourdface.figure_table`).

Each reads a sequence's raw frames (the data root), its first chunk of cleaned frames and
its cleaning QC (``qc.csv``), draws with :mod:`fourdface.figures.ch4`, and writes the PNG
and the CSV of what it shows. Only frames cleaned from themselves are used (``ok`` and not
``replaced`` in the QC), so a cleaned frame's vertices are positions of its raw frame: the
raw frames are read in mm, their coordinates times ``mm_per_unit`` (the data root's
:attr:`~fourdface.io.manifest.Manifest.mm_per_unit`, a rule param), as the cleaning read
them. Figs. 4.5 and 4.7 use the raw frames' atlases only.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.errors import CaptureFormatError
from fourdface.figures import ch4, ch4_analysis
from fourdface.io.cleaned import read_clean_qc
from fourdface.io.figures import save_figure
from fourdface.io.manifest import frame_name, obj_files
from fourdface.io.obj import read_obj
from fourdface.mesh import clean_frame, count_topology
from fourdface.mesh.capture import CaptureMesh
from fourdface.preprocess import CleanParams

PathLike = str | Path

REPAIR_FIGURES: dict[str, tuple[str, int]] = {
    "fig4_10_non_manifold_edge": ("non_manifold_edge", 1),
    "fig4_11_non_manifold_vertex": ("non_manifold_vertex", 2),
    "fig4_14_regular_holes": ("regular_hole", 2),
    "fig4_15_holes_with_faces": ("hole_with_faces", 1),
    "fig4_16_pinched_holes": ("pinched_hole", 1),
}
"""Per repair figure: the case it shows (:func:`fourdface.figures.ch4_analysis.find_repair_cases`)
and how many instances (Figs. 4.11 and 4.14 show two)."""
CUT_PATCH = "a cut patch (no such defect in the run's frames)"
"""The frame name of a repair figure drawn on :func:`fourdface.figures.ch4_analysis.cut_patch`."""


def usable_frames(qc: PathLike, chunk: PathLike) -> list[tuple[str, Path]]:
    """``(raw OBJ name, cleaned OBJ)`` of the frames of a cleaned chunk that were cleaned
    from themselves, in frame order.

    Raises
    ------
    CaptureFormatError
        If no frame of the chunk qualifies.
    """
    table = read_clean_qc(qc, ("frame", "raw", "ok"))
    chunk = Path(chunk)
    ok = table["ok"].astype(str).str.lower().eq("true")
    if "replaced" in table:
        ok &= ~table["replaced"].astype(str).str.lower().eq("true")
    pairs = [
        (str(row.raw), chunk / f"{frame_name(int(row.frame))}.obj")
        for row in table[ok].itertuples()
        if (chunk / f"{frame_name(int(row.frame))}.obj").is_file()
    ]
    if not pairs:
        raise CaptureFormatError(chunk, "no frame of this chunk was cleaned from itself")
    return pairs


def _first_frame(
    raw: PathLike, chunk: PathLike, qc: PathLike, mm_per_unit: float = 1.0
) -> tuple[CaptureMesh, CaptureMesh]:
    name, cleaned = usable_frames(qc, chunk)[0]
    return read_obj(Path(raw) / name, mm_per_unit=mm_per_unit), read_obj(cleaned)


def fig4_2_texture_seams(
    raw: PathLike,
    chunk: PathLike,
    qc: PathLike,
    png: PathLike,
    csv: PathLike,
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Fig. 4.2: the camera views and seams of the first usable raw frame."""
    mesh, _ = _first_frame(raw, chunk, qc, mm_per_unit)
    fig, table = ch4.texture_seams_figure(mesh, ch4_analysis.atlas_views(mesh.texture))
    table.insert(0, "frame", mesh.source.name)
    return save_figure(fig, png, table, csv)


def fig4_5_atlas_layouts(raw: PathLike, png: PathLike, csv: PathLike) -> pd.DataFrame:
    """Fig. 4.5: the first raw frame of each atlas layout (side by side, stacked) of a
    sequence; the first two frames where the sequence has one layout only."""
    found: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}
    firsts = []
    for path in obj_files(raw):
        atlas = read_obj(path, materials=True).texture
        boxes = ch4_analysis.atlas_views(atlas)
        firsts.append((path.stem, atlas, boxes))
        found.setdefault(ch4_analysis.atlas_layout(boxes), (path.stem, atlas, boxes))
        if len(found) == 2:
            break
    shown = list(found.values()) if len(found) == 2 else firsts[:2]
    names, atlases, boxes = zip(*shown, strict=True)
    fig, table = ch4.atlas_layouts_figure(atlases, boxes, names)
    return save_figure(fig, png, table, csv)


def fig4_6_duplicate_vertices(
    raw: PathLike,
    chunk: PathLike,
    qc: PathLike,
    png: PathLike,
    csv: PathLike,
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Fig. 4.6: the first usable raw frame with and without its seam duplicates."""
    mesh, _ = _first_frame(raw, chunk, qc, mm_per_unit)
    fig, table = ch4.duplicate_vertices_figure(mesh, ch4_analysis.atlas_views(mesh.texture))
    table.insert(0, "frame", mesh.source.name)
    return save_figure(fig, png, table, csv)


def fig4_7_atlas_and_utm(
    raw: PathLike, chunk: PathLike, qc: PathLike, png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 4.7: the first usable raw frame's atlas beside its cleaned frame's UTM."""
    mesh, cleaned = _first_frame(raw, chunk, qc)
    fig, table = ch4.atlas_and_utm_figure(
        mesh.texture, ch4_analysis.atlas_views(mesh.texture), cleaned.texture
    )
    table.insert(0, "frame", mesh.source.name)
    return save_figure(fig, png, table, csv)


def repair_figure(
    figure: str,
    raw: PathLike,
    chunk: PathLike,
    qc: PathLike,
    png: PathLike,
    csv: PathLike,
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Figs. 4.10, 4.11, 4.14-4.16: the first instances of the figure's defect in the
    usable frames of a chunk (:data:`REPAIR_FIGURES`), before, opened and after repair;
    instances whose repair added faces nearby (a hole filled) come first. Where no frame
    has one, a small patch with the defect cut for the purpose
    (:func:`fourdface.figures.ch4_analysis.cut_patch`), cleaned by
    :func:`fourdface.mesh.clean_frame` with its defaults, named :data:`CUT_PATCH` in the
    figure and the table.
    """
    kind, wanted = REPAIR_FIGURES[figure]
    filled: list[tuple] = []
    unfilled: list[tuple] = []
    for name, cleaned_path in usable_frames(qc, chunk):
        welded = ch4_analysis.WeldedFrame.of(
            read_obj(Path(raw) / name, load_texture=False, mm_per_unit=mm_per_unit)
        )
        cleaned = read_obj(cleaned_path, load_texture=False, materials=False)
        faces = ch4_analysis.cleaned_in_raw(welded, cleaned.vertices)[cleaned.faces]
        for case in ch4_analysis.find_repair_cases(welded, faces):
            if case.kind != kind:
                continue
            found = (ch4_analysis.added_near(welded, faces, case) > 0, welded, faces, case, name)
            (filled if found[0] else unfilled).append(found)
        if len(filled) >= wanted:
            break
    chosen = (filled + unfilled)[:wanted]  # repairs that filled a hole first
    if not chosen:
        positions, faces = ch4_analysis.cut_patch(kind)
        patch = CaptureMesh(positions, faces)
        welded, cleaned = ch4_analysis.WeldedFrame.of(patch), clean_frame(patch)
        faces = ch4_analysis.cleaned_in_raw(welded, cleaned.vertices)[cleaned.faces]
        cases = [c for c in ch4_analysis.find_repair_cases(welded, faces) if c.kind == kind]
        chosen = [(True, welded, faces, cases[0], CUT_PATCH)]
    _, frames, cleaned_faces, cases, names = zip(*chosen, strict=True)
    fig, table = ch4.repair_cases_figure(frames, cleaned_faces, cases, names)
    return save_figure(fig, png, table, csv)


def fig4_19_scaled_uv(
    raw: PathLike,
    chunk: PathLike,
    qc: PathLike,
    clean: CleanParams,
    png: PathLike,
    csv: PathLike,
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Fig. 4.19: the new faces whose uv triangle was scaled, in the first usable raw
    frame that has some, cleaned again with the run's ``clean`` settings (the cleaned OBJ
    keeps only its UTM uv, not the atlas uv its new faces were given).

    Raises
    ------
    CaptureFormatError
        If no usable frame of the chunk has a scaled new face.
    """
    for name, _ in usable_frames(qc, chunk):
        mesh = read_obj(Path(raw) / name, mm_per_unit=mm_per_unit)
        cleaned = clean_frame(mesh, **dataclasses.asdict(clean))
        threshold = ch4.uv_perimeter(mesh.corner_uv).mean() * clean.uv_perimeter_threshold_scale
        before = mesh.vertex_uv()[cleaned.corner_source_vertex]
        after = cleaned.atlas_corner_uv
        moved = cleaned.new_face & np.any(np.abs(before - after) > 1e-12, axis=(1, 2))
        if moved.any():
            order = np.argsort(-ch4.uv_perimeter(before[moved]))
            fig, table = ch4.scaled_uv_figure(
                mesh.texture,
                ch4_analysis.atlas_views(mesh.texture),
                before[moved][order],
                after[moved][order],
                float(threshold),
            )
            table.insert(0, "frame", name)
            return save_figure(fig, png, table, csv)
    raise CaptureFormatError(chunk, "no usable frame has a new face with a scaled uv triangle")


def fig4_20_unified_texture_map(
    raw_obj: PathLike,
    cleaned_obj: PathLike,
    png: PathLike,
    csv: PathLike,
    mm_per_unit: float = 1.0,
) -> pd.DataFrame:
    """Fig. 4.20: one frame before and after pre-processing; the CSV holds the topology
    counts of both meshes (:func:`fourdface.mesh.count_topology`)."""
    raw, cleaned = read_obj(raw_obj, mm_per_unit=mm_per_unit), read_obj(cleaned_obj)
    table = pd.DataFrame(
        [
            {"mesh": "raw", **count_topology(raw).to_dict()},
            {"mesh": "cleaned", **count_topology(cleaned).to_dict()},
        ]
    )
    fig = ch4.utm_figure(raw, cleaned, table.set_index("mesh"))
    return save_figure(fig, png, table, csv)


def fig4_25_flattening_failure(
    chunk: PathLike, qc: PathLike, png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 4.25: the first usable cleaned frame flattened with the loop a perimeter rule
    pins (the longest; where that is the outline, the longest inner loop, as a complex ear
    rim would be) and with the outline of largest vector area that the pipeline pins."""
    from fourdface.utm import render_utm

    _, cleaned_path = usable_frames(qc, chunk)[0]
    cleaned = read_obj(cleaned_path)
    loops = ch4_analysis.loop_table(cleaned.vertices, cleaned.faces)
    inner = loops[~loops["outline"]]
    if inner.empty:
        raise CaptureFormatError(cleaned_path, "the cleaned frame has no loop but its outline")
    wrong = int(
        loops.index[loops["by_perimeter"]][0]
        if not loops.loc[loops["by_perimeter"], "outline"].any()
        else inner["perimeter_mm"].idxmax()
    )
    loops["pinned"] = loops.index == wrong
    failed_uv = ch4_analysis.pinned_map(
        cleaned.vertices, cleaned.faces, loops.attrs["loops"], wrong
    )
    failed_utm = render_utm(
        failed_uv, cleaned.faces, cleaned.corner_uv, cleaned.texture, cleaned.texture.shape[0]
    )
    fig, table = ch4.flattening_failure_figure(cleaned, loops, failed_uv, failed_utm)
    table.insert(0, "frame", cleaned_path.name)
    return save_figure(fig, png, table, csv)


def entry_point(figure: str) -> Callable[..., pd.DataFrame]:
    """The function that draws ``figure`` (a rule name such as ``fig4_2_texture_seams``):
    the function of that name, or :func:`repair_figure` for one of
    :data:`REPAIR_FIGURES`."""
    if figure in REPAIR_FIGURES:
        return functools.partial(repair_figure, figure)
    return globals()[figure]
