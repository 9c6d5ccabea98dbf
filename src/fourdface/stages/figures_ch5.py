"""File-to-file entry points of the chapter 5 figures (rule ``thesis_figure`` of
``workflow/rules/figures.smk``; their inputs: :mod:`fourdface.figure_table`).

Each reads the workflow's outputs (cleaned frames and their UTMs, landmark tracks, the
registration mask, registered frames), renders the meshes through :mod:`fourdface.render`
and draws with :mod:`fourdface.figures.ch5`; each writes a PNG and the CSV of the data it
shows and returns that table.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd
from scipy.spatial import cKDTree

from fourdface import layout
from fourdface.config import TrackSettings
from fourdface.errors import CaptureFormatError
from fourdface.figures.ch5 import (
    Panel,
    SnapExample,
    concave_delaunay,
    edge_segments,
    face_camera,
    landmark_colours,
    local_search_figure,
    panel_grid,
    ring_colours,
    snapping_cases_figure,
    tracked_smile_figure,
)
from fourdface.io.cleaned import cleaned_frame_paths, cleaned_frame_sources
from fourdface.io.figures import save_figure
from fourdface.io.landmarks import (
    LANDMARK_NAMES,
    read_annotation,
    read_landmark_track,
    read_landmarks,
)
from fourdface.io.mask import read_mask
from fourdface.io.obj import read_obj
from fourdface.io.registered import (
    read_registered_frame,
    read_registered_uv,
    registered_frame_paths,
)
from fourdface.mesh.capture import CaptureMesh
from fourdface.mesh.frame import FrameSurface
from fourdface.mesh.geometry import uv_to_pixel
from fourdface.register.frames import register_frame
from fourdface.register.mask import RegistrationMask
from fourdface.register.snap import CASE_NAMES
from fourdface.render.offscreen import OrthoCamera, render_view
from fourdface.track.descriptor import (
    descriptor_raster,
    raster_feature,
    ring_faces,
    tangent_axes,
)
from fourdface.track.evaluate import tracking_errors
from fourdface.track.search import LandmarkTracker

PathLike = str | Path
FloatArray = npt.NDArray[np.float64]

VIEW = (320, 380)
"""``(width, height)`` of a face render, pixels."""
ZOOM = (300, 300)
"""``(width, height)`` of a close-up render (Figs. 5.14-5.16), pixels."""
GREY = np.full((2, 2, 3), 200, dtype=np.uint8)
"""An untextured surface's texture."""


def _mask(mask_obj: PathLike) -> RegistrationMask:
    mask_obj = Path(mask_obj)
    return read_mask(mask_obj)


def _cleaned(clean_qc: PathLike, frame: int) -> CaptureMesh:
    """The cleaned frame that stands for ``frame`` (its replacement where it failed)."""
    return read_obj(cleaned_frame_sources(clean_qc).loc[frame, "path"])


def _render(mesh: CaptureMesh, camera: OrthoCamera) -> npt.NDArray[np.uint8]:
    return render_view(mesh.vertices, mesh.faces, mesh.corner_uv, mesh.texture, camera)[0]


def _render_registered(
    vertices: npt.ArrayLike, mask: RegistrationMask, texture: npt.ArrayLike, camera: OrthoCamera
) -> npt.NDArray[np.uint8]:
    return render_view(vertices, mask.faces, mask.uv[mask.faces], texture, camera)[0]


def _registered(chunk_dirs: Sequence[PathLike], near: int | None = None) -> tuple[int, Path]:
    """``(frame, chunk folder)`` of the registered frame nearest ``near`` (None: the first)."""
    found = registered_frame_paths(chunk_dirs)
    if not found:
        raise CaptureFormatError(Path(chunk_dirs[0]), "no registered frame in these chunks")
    frames = np.array([f for f, _, _ in found])
    k = 0 if near is None else int(np.argmin(np.abs(frames - near)))
    return int(frames[k]), found[k][1].parent


def _registered_uv(chunk_dir: Path, frame: int) -> FloatArray:
    """``(n_mask, 2)`` where each mask vertex lies in the UTM of the frame it was registered on."""
    return read_registered_uv(layout.frame_file(chunk_dir, frame, ".npz"))


def _sequence_of(chunk_dir: PathLike) -> str:
    return Path(chunk_dir).parent.name


def fig5_3_tracked_frames(
    clean_qc: PathLike,
    registered: Sequence[PathLike],
    mask_obj: PathLike,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.3: the first, middle and last frame of a sequence with its tracking mesh.

    The tracking mesh is the registration mask carried through the sequence by the dense
    registration (the pipeline's dense tracked points, as the thesis's optical-flow
    points of 5.2 were), drawn as a wireframe over each cleaned frame.

    Returns
    -------
    pandas.DataFrame
        ``frame, vertex, x, y, z``: the tracked points of the frames shown, mm.
    """
    mask = _mask(mask_obj)
    found = registered_frame_paths(registered)
    if not found:
        raise CaptureFormatError(Path(registered[0]), "no registered frame in these chunks")
    shown = sorted({found[k][0] for k in (0, len(found) // 2, len(found) - 1)})
    panels, tables = [], []
    for frame in shown:
        folder = next(npz.parent for f, npz, _ in found if f == frame)
        vertices, _ = read_registered_frame(folder, frame)
        camera = face_camera(vertices, VIEW, margin=0.08)
        xy = camera.project(vertices)
        panels.append(
            Panel(
                _render(_cleaned(clean_qc, frame), camera),
                f"{_sequence_of(folder)} frame {frame}",
                points=xy,
                point_size=1.5,
                point_colours="yellow",
                segments=edge_segments(xy, mask.faces),
            )
        )
        tables.append(
            pd.DataFrame(vertices, columns=["x", "y", "z"]).assign(
                frame=frame, vertex=np.arange(len(vertices))
            )
        )
    fig = panel_grid([panels], panel_inches=3.0)
    table = pd.concat(tables)[["frame", "vertex", "x", "y", "z"]]
    return save_figure(fig, png, table, csv)


def _triangulated_frame(
    clean_qc: PathLike, registered: Sequence[PathLike]
) -> tuple[int, CaptureMesh, FloatArray, FloatArray, npt.NDArray[np.int64]]:
    """A sequence's first registered frame: ``(frame, cleaned mesh, points (n, 3), their
    uv (n, 2), the concave Delaunay triangulation of the uv (m, 3))``."""
    frame, folder = _registered(registered)
    vertices, _ = read_registered_frame(folder, frame)
    uv = _registered_uv(folder, frame)
    return frame, _cleaned(clean_qc, frame), vertices.astype(np.float64), uv, concave_delaunay(uv)


def fig5_7_triangulated_uv(
    clean_qc: PathLike, registered: Sequence[PathLike], png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 5.7: a frame's tracked points at their uv in its Unified Texture Map, and their
    2D concave Delaunay triangulation there (5.2.2).

    Returns
    -------
    pandas.DataFrame
        ``vertex, u, v`` of the tracked points.
    """
    frame, mesh, _, uv, tri = _triangulated_frame(clean_qc, registered)
    utm = mesh.texture
    xy = uv_to_pixel(uv, utm.shape)
    title = f"{_sequence_of(registered[0])} frame {frame}: UTM"
    fig = panel_grid(
        [
            [
                Panel(utm, f"{title} with {len(uv)} tracked points", points=xy, point_size=2),
                Panel(
                    utm,
                    f"2D Delaunay (concave hull): {len(tri)} triangles",
                    segments=edge_segments(xy, tri),
                    segment_colour="yellow",
                ),
            ]
        ],
        panel_inches=4.0,
    )
    table = pd.DataFrame({"vertex": np.arange(len(uv)), "u": uv[:, 0], "v": uv[:, 1]})
    return save_figure(fig, png, table, csv)


def fig5_8_tracked_mesh(
    clean_qc: PathLike, registered: Sequence[PathLike], png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 5.8: the tracked point cloud of a frame triangulated by its uv (Fig. 5.7):
    triangulated, triangulated with texture, and texture only.

    Returns
    -------
    pandas.DataFrame
        ``triangle, a, b, c``: the triangles (indices of the tracked points).
    """
    frame, mesh, vertices, uv, tri = _triangulated_frame(clean_qc, registered)
    camera = face_camera(vertices, VIEW, margin=0.05)
    segments = edge_segments(camera.project(vertices), tri)
    plain = render_view(vertices, tri, np.zeros((len(tri), 3, 2)), GREY, camera)[0]
    textured = render_view(vertices, tri, uv[tri], mesh.texture, camera)[0]
    fig = panel_grid(
        [
            [
                Panel(plain, "(a) triangulated point cloud", segments=segments, segment_colour="k"),
                Panel(textured, "(b) triangulated, with texture", segments=segments),
                Panel(textured, "(c) texture only"),
            ]
        ],
        panel_inches=3.0,
        title=f"{_sequence_of(registered[0])} frame {frame}",
    )
    table = pd.DataFrame(tri, columns=["a", "b", "c"])
    table.insert(0, "triangle", np.arange(len(tri)))
    return save_figure(fig, png, table, csv)


def _annotated_point(clean_qc: PathLike, annotation: PathLike, landmark: str):
    """The annotated frame (its mesh and :class:`FrameSurface`), the annotation, and the
    surface point of ``landmark`` on it."""
    if landmark not in LANDMARK_NAMES:
        raise ValueError(f"unknown landmark {landmark!r}; expected one of {LANDMARK_NAMES}")
    frame, landmarks = read_annotation(annotation)
    mesh = _cleaned(clean_qc, frame)
    surface = FrameSurface.from_mesh(mesh)
    point = surface.closest_point(landmarks[LANDMARK_NAMES.index(landmark)])
    return frame, mesh, surface, landmarks, point


def _close_up(point: npt.ArrayLike, half_mm: float) -> OrthoCamera:
    p = np.asarray(point, dtype=np.float64)
    return OrthoCamera.framing(np.stack([p - half_mm, p + half_mm]), ZOOM)


def _square(
    camera: OrthoCamera, centre: npt.ArrayLike, axes: FloatArray, half: float
) -> FloatArray:
    """``(4, 2)`` pixels of the square of side ``2 half`` (mm) about ``centre`` on the
    tangent plane with rows ``axes`` = (e1, e2, n)."""
    signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    return camera.project(np.asarray(centre) + half * signs @ np.asarray(axes)[:2])


def _ring_of_faces(surface: FrameSurface, face: int, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """``(faces, ring)``: the n-ring neighbourhood of ``face`` and each face's ring."""
    within = [ring_faces(surface, [face], k)[0] for k in range(rings + 1)]
    faces = within[-1]
    ring = np.full(len(faces), rings)
    for k in range(rings - 1, -1, -1):
        ring[np.isin(faces, within[k])] = k
    return faces, ring


def fig5_14_n_ring_neighbourhood(
    clean_qc: PathLike,
    annotation: PathLike,
    track: TrackSettings,
    landmark: str,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.14: the n-ring neighbourhood of a landmark on its annotated frame: (a) the
    face f_0 holding the point P, (b) its first ring, (c) all ``track.rings`` rings.

    Returns
    -------
    pandas.DataFrame
        ``face, ring`` of the neighbourhood's faces.
    """
    rings = track.search.descriptor.rings
    frame, mesh, surface, _, point = _annotated_point(clean_qc, annotation, landmark)
    faces, ring = _ring_of_faces(surface, point.face, rings)
    extent = np.abs(surface.vertices[surface.faces[faces]] - point.xyz).max()
    camera = _close_up(point.xyz, 1.15 * extent)
    image = _render(mesh, camera)
    tri = camera.project(surface.vertices)[surface.faces[faces]]
    colours = ring_colours(ring, rings)
    p = camera.project(point.xyz[None])
    panels = [
        Panel(
            image,
            f"(a) face f_0 holding P ({landmark})",
            points=p,
            polygons=tri[ring == 0],
            polygon_colours=colours[ring == 0],
        ),
        Panel(
            image,
            "(b) first ring of f_0",
            points=p,
            polygons=tri[ring <= 1],
            polygon_colours=colours[ring <= 1],
        ),
        Panel(
            image,
            f"(c) {rings}-ring neighbourhood: {len(faces)} faces",
            points=p,
            polygons=tri,
            polygon_colours=colours,
        ),
    ]
    fig = panel_grid([panels], panel_inches=3.0, title=f"frame {frame}")
    return save_figure(fig, png, pd.DataFrame({"face": faces, "ring": ring}), csv)


def fig5_15_descriptor(
    clean_qc: PathLike,
    annotation: PathLike,
    track: TrackSettings,
    landmark: str,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.15: the texture descriptor D(P) of a landmark on its annotated frame: (a) P
    and its n-ring neighbourhood, (b) the neighbourhood's texture warped onto its tangent
    plane with the square cut out, (c) the square discretised into r x r pixels: D(P); and
    (d) the shape descriptor of the same square (Gaussian curvature, 5.5.5).

    Returns
    -------
    pandas.DataFrame
        ``row, column, red, green, blue, gaussian_curvature`` of every descriptor pixel
        (RGB in [0, 1], curvature 1/mm^2; empty where no face covers the pixel).
    """
    frame, mesh, surface, _, point = _annotated_point(clean_qc, annotation, landmark)
    params = track.search.descriptor.fixed(surface)
    faces, ring = _ring_of_faces(surface, point.face, params.rings)
    axes = tangent_axes(surface, faces)
    offsets = (surface.vertices[surface.faces[faces]] - point.xyz).reshape(-1, 3) @ axes[:2].T
    extent = float(np.abs(offsets).max())
    camera = _close_up(point.xyz, 1.15 * extent)
    tri = camera.project(surface.vertices)[surface.faces[faces]]
    plane_size = 161
    centre = (plane_size - 1) / 2.0
    plane_pixel = extent / centre
    plane = raster_feature(
        surface,
        descriptor_raster(surface, point, params.rings, plane_pixel, plane_size, axes),
        "texture",
    )
    r, pixel = params.resolution, params.pixel(surface)
    square = descriptor_raster(surface, point, params.rings, pixel, r, axes)
    texture = raster_feature(surface, square, "texture")
    curvature = raster_feature(surface, square, "curvature")[..., 0]
    half = params.half_width(surface) / plane_pixel
    colours = ring_colours(ring, params.rings, alpha=0.25)
    panels = [
        Panel(
            _render(mesh, camera),
            f"(a) P ({landmark}), {params.rings}-ring neighbourhood",
            points=camera.project(point.xyz[None]),
            polygons=tri,
            polygon_colours=colours,
        ),
        Panel(
            np.where(np.isnan(plane), 1.0, plane),
            "(b) warped onto the tangent plane",
            boxes=[(centre - half, centre - half, 2 * half, 2 * half)],
        ),
        Panel(np.where(np.isnan(texture), 1.0, texture), f"(c) descriptor D(P): {r}x{r}x3"),
        Panel(curvature, "(d) shape: Gaussian curvature (1/mm²)", cmap="coolwarm"),
    ]
    fig = panel_grid([panels], panel_inches=2.8, title=f"frame {frame}, pixel {pixel:.2f} mm")
    rows, cols = np.indices((r, r))
    table = pd.DataFrame(
        {
            "row": rows.ravel(),
            "column": cols.ravel(),
            "red": texture[..., 0].ravel(),
            "green": texture[..., 1].ravel(),
            "blue": texture[..., 2].ravel(),
            "gaussian_curvature": curvature.ravel(),
        }
    )
    return save_figure(fig, png, table, csv)


def fig5_16_local_search(
    clean_qc: PathLike,
    annotation: PathLike,
    track: TrackSettings,
    landmark: str,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.16: the local search of a landmark from its annotated frame k to frame k+1
    (k-1 when k is the last): the search pattern D(P_k), the search space X_S around the
    initial estimate (the surface point of frame k+1 closest to P_k), the score of every
    window X_i and the best one, P_{k+1}.

    Returns
    -------
    pandas.DataFrame
        ``row, column, score`` of every candidate window (inf where too little overlaps).
    """
    k, mesh, surface, landmarks, _ = _annotated_point(clean_qc, annotation, landmark)
    paths = cleaned_frame_sources(clean_qc)["path"]
    k1 = k + 1 if k + 1 < len(paths) else k - 1
    mesh1 = read_obj(paths.iloc[k1])
    surface1 = FrameSurface.from_mesh(mesh1)
    i = LANDMARK_NAMES.index(landmark)
    tracker = LandmarkTracker(surface, landmarks, track.search)
    feature = tracker.params.features[0]
    pattern, axes, p_k = tracker.pattern(i, feature), tracker.axes[i], tracker.points[i]
    result = tracker.step(surface1)[i]
    dp = tracker.params.descriptor
    r, s = dp.resolution, tracker.params.radius
    pixel = dp.pixel(surface1)
    extra = int(np.ceil(s * pixel / max(surface1.median_edge, 1e-9))) + 1
    raster = descriptor_raster(surface1, result.initial, dp.rings + extra, pixel, r + 2 * s, axes)
    space = raster_feature(surface1, raster, feature)
    scores = result.scores
    best = np.unravel_index(int(np.argmin(scores)), scores.shape)
    half = 0.5 * (r + 2 * s) * pixel  # of the search space, mm
    cam0, cam1 = _close_up(p_k.xyz, 1.3 * half), _close_up(result.initial.xyz, 1.3 * half)
    frame_k = Panel(
        _render(mesh, cam0),
        f"frame {k}: P_k ({landmark}), pattern",
        points=cam0.project(p_k.xyz[None]),
        point_size=16,
        polygons=[_square(cam0, p_k.xyz, axes, 0.5 * r * pixel)],
        polygon_colours=[(1.0, 1.0, 0.0, 0.15)],
    )
    frame_k1 = Panel(
        _render(mesh1, cam1),
        f"frame {k1}: estimate (white), P_k+1 (green)",
        points=cam1.project(np.stack([result.initial.xyz, result.point.xyz])),
        point_colours=["white", "lime"],
        point_size=16,
        polygons=[_square(cam1, result.initial.xyz, axes, half)],
        polygon_colours=[(1.0, 1.0, 0.0, 0.15)],
    )
    fig = local_search_figure(frame_k, pattern, frame_k1, space, scores, best)
    rows, cols = np.indices(scores.shape)
    table = pd.DataFrame({"row": rows.ravel(), "column": cols.ravel(), "score": scores.ravel()})
    return save_figure(fig, png, table, csv)


def fig5_17_tracked_smile(
    smile_qc: PathLike,
    smile_tracks: PathLike,
    convo_tracks: PathLike,
    convo_truth: PathLike,
    convo_flow: PathLike,
    fps: float,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.17: the first, middle and last frame of a smile with its tracked landmarks,
    and the mean landmark error over time on a conversation capture of the 3D tracker and
    the 2D optical-flow baseline (rule ``track_flow``; against the synthetic truth).

    Returns
    -------
    pandas.DataFrame
        The errors plotted (:func:`tracking_errors` rows with a ``method`` column).
    """
    smile = cleaned_frame_paths(Path(smile_qc).parent)
    _, smile_points, _ = read_landmark_track(smile_tracks)
    shown = [0, len(smile) // 2, len(smile) - 1]
    images, points = [], []
    for k in shown:
        camera = face_camera(smile_points[k], (384, 384))
        images.append(_render(read_obj(smile[k]), camera))
        points.append(camera.project(smile_points[k]))
    _, truth, _ = read_landmark_track(Path(convo_truth) / "landmarks.csv")
    _, tracked, _ = read_landmark_track(convo_tracks)
    _, flow, _ = read_landmark_track(convo_flow)
    errors = {
        "3D neighbourhood descriptors (5.5)": tracking_errors(tracked, truth),
        "2D optical flow on renders": tracking_errors(flow, truth),
    }
    fig = tracked_smile_figure(images, points, [f"frame {k}" for k in shown], errors, fps)
    table = pd.concat([e.assign(method=name) for name, e in errors.items()])
    return save_figure(fig, png, table, csv)


def fig5_18_annotated_registered(
    mask_obj: PathLike,
    subjects: Sequence[str],
    clean_qcs: Sequence[PathLike],
    annotations: Sequence[PathLike],
    registered: Sequence[PathLike],
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.18: two subjects' annotated frames and their registrations: the reference
    subject's annotated frame (a) and the registration mask cut from it (b), another
    subject's annotated frame (c) and its registration to the mask (d).

    ``subjects``, ``clean_qcs``, ``annotations`` and ``registered`` (the registered chunk
    folder holding the annotated frame) are per subject, the reference subject first.

    Returns
    -------
    pandas.DataFrame
        Per subject: ``subject, sequence, frame, cleaned_vertices, registered_vertices``.
    """
    mask = _mask(mask_obj)
    panels, rows = [], []
    letters = iter("abcdefgh")
    for j, (subject, qc, annotation, folder) in enumerate(
        zip(subjects, clean_qcs, annotations, registered, strict=True)
    ):
        frame, landmarks = read_annotation(annotation)
        mesh = _cleaned(qc, frame)
        camera = face_camera(landmarks, VIEW)
        vertices, texture = read_registered_frame(folder, frame)
        shown = mask.vertices if j == 0 else vertices
        registered_name = "registration mask" if j == 0 else "registered to the mask"
        panels += [
            Panel(
                _render(mesh, camera),
                f"({next(letters)}) subject {subject}: annotated",
                points=camera.project(landmarks),
                point_colours=landmark_colours(),
            ),
            Panel(
                _render_registered(shown, mask, texture, camera),
                f"({next(letters)}) subject {subject}: {registered_name}",
            ),
        ]
        rows.append(
            {
                "subject": subject,
                "sequence": _sequence_of(folder),
                "frame": frame,
                "cleaned_vertices": len(mesh.vertices),
                "registered_vertices": len(vertices),
            }
        )
    fig = panel_grid([panels], panel_inches=2.6)
    return save_figure(fig, png, pd.DataFrame(rows), csv)


def fig5_19_textured_wireframe(
    registered: Sequence[PathLike],
    subjects: Sequence[str],
    mask_obj: PathLike,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.19: a registered frame of each subject, textured, with the mask's wireframe
    (every subject's mesh has the same vertices and faces).

    Returns
    -------
    pandas.DataFrame
        Per subject: ``subject, sequence, frame, vertices, faces``.
    """
    mask = _mask(mask_obj)
    panels, rows = [], []
    for subject, folder in zip(subjects, registered, strict=True):
        frame, folder = _registered([folder])
        vertices, texture = read_registered_frame(folder, frame)
        camera = face_camera(vertices, VIEW, margin=0.05)
        segments = edge_segments(camera.project(vertices), mask.faces)
        image = _render_registered(vertices, mask, texture, camera)
        panels.append(Panel(image, f"subject {subject} frame {frame}", segments=segments))
        rows.append(
            {
                "subject": subject,
                "sequence": _sequence_of(folder),
                "frame": frame,
                "vertices": len(vertices),
                "faces": len(mask.faces),
            }
        )
    fig = panel_grid([panels], panel_inches=3.0)
    return save_figure(fig, png, pd.DataFrame(rows), csv)


def snap_example(
    vertices: npt.ArrayLike,
    faces: npt.ArrayLike,
    v_i: npt.ArrayLike,
    v_r: npt.ArrayLike,
    case: str,
) -> SnapExample:
    """A :class:`SnapExample` of the warped vertex ``v_i`` snapped to ``v_r`` on the mesh
    ``vertices (V, 3)``, ``faces (F, 3)``: the faces attached to its closest vertex V_c
    and their neighbours."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    used = np.unique(f)
    v_c = int(used[cKDTree(v[used]).query(np.asarray(v_i, dtype=np.float64))[1]])
    attached = (f == v_c).any(axis=1)
    near = np.isin(f, np.unique(f[attached])).any(axis=1)
    return SnapExample(
        case=case,
        triangles=v[f[near]],
        attached=attached[near],
        v_i=np.asarray(v_i, dtype=np.float64),
        v_r=np.asarray(v_r, dtype=np.float64),
        v_c=v[v_c],
    )


def fig5_20_snapping_cases(
    mask_obj: PathLike, clean_qc: PathLike, annotation: PathLike, png: PathLike, csv: PathLike
) -> pd.DataFrame:
    """Fig. 5.20: the three snapping cases on an annotated frame of a subject other than
    the mask's: the mask TPS-warped to the frame's annotation and snapped (5.6.2), with,
    per case, the vertex of median snapping distance.

    Returns
    -------
    pandas.DataFrame
        Per case: ``case, vertices, example_vertex, distance_mm`` (the example's distance
        from v_i to v_r; empty where the case did not occur).
    """
    mask = _mask(mask_obj)
    frame, landmarks = read_annotation(annotation)
    mesh = _cleaned(clean_qc, frame)
    registered = register_frame(mask, mesh.vertices, mesh.faces, landmarks)
    snapped = registered.snapped
    examples: dict[str, SnapExample | None] = {}
    rows = []
    for code, name in CASE_NAMES.items():
        which = np.flatnonzero(snapped.case == code)
        example, distance = None, np.nan
        if len(which):
            order = which[np.argsort(snapped.distance[which])]
            example = int(order[len(order) // 2])
            distance = float(snapped.distance[example])
            examples[name] = snap_example(
                mesh.vertices,
                mesh.faces,
                registered.warped[example],
                registered.vertices[example],
                name,
            )
        else:
            examples[name] = None
        rows.append(
            {
                "case": name,
                "vertices": len(which),
                "example_vertex": example,
                "distance_mm": distance,
            }
        )
    table = pd.DataFrame(rows)
    fig = snapping_cases_figure(examples, dict(zip(table["case"], table["vertices"], strict=True)))
    return save_figure(fig, png, table, csv)


def fig5_21_registered_frames(
    registered: Sequence[PathLike],
    clean_qcs: Sequence[PathLike],
    mask_obj: PathLike,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Fig. 5.21: per subject (a column each), a frame's Unified Texture Map (top; its
    layout differs from frame to frame) and the same frame's registered texture map
    (bottom; one layout, the mask's, for every frame and subject).

    Returns
    -------
    pandas.DataFrame
        Per column: ``sequence, frame, cleaned_vertices, registered_vertices``.
    """
    mask = _mask(mask_obj)
    top, bottom, rows = [], [], []
    for folder, qc in zip(registered, clean_qcs, strict=True):
        frame, folder = _registered([folder])
        cleaned = _cleaned(qc, frame)
        _, texture = read_registered_frame(folder, frame)
        sequence = _sequence_of(folder)
        top.append(Panel(cleaned.texture, f"{sequence} frame {frame}: UTM"))
        xy = uv_to_pixel(mask.uv, texture.shape)
        bottom.append(
            Panel(
                texture,
                "registered texture map",
                segments=edge_segments(xy, mask.faces),
                segment_colour=(1.0, 1.0, 1.0, 0.25),
            )
        )
        rows.append(
            {
                "sequence": sequence,
                "frame": frame,
                "cleaned_vertices": len(cleaned.vertices),
                "registered_vertices": len(mask.vertices),
            }
        )
    fig = panel_grid([top, bottom], panel_inches=2.6)
    return save_figure(fig, png, pd.DataFrame(rows), csv)


def fig5_22_subject_frames(
    subject: str,
    clean_qcs: Sequence[PathLike],
    tracks: Sequence[PathLike],
    registered: Sequence[PathLike],
    frames: Sequence[int],
    mask_obj: PathLike,
    png: PathLike,
    csv: PathLike,
) -> pd.DataFrame:
    """Figs. 5.22-5.25: frames of one subject's sequences, each from a different stage
    (beginning, middle, end): the cleaned frame with its tracked landmarks (top) and the
    registered mesh (bottom).

    ``clean_qcs``, ``tracks`` (the descriptor tracker's landmark tracks), ``registered``
    (the registered chunk folder of the frame) and ``frames`` are per column; the
    registered frame nearest each requested frame is shown.

    Returns
    -------
    pandas.DataFrame
        Per column: ``subject, sequence, frame, cleaned_vertices, registered_vertices``.
    """
    mask = _mask(mask_obj)
    colours = landmark_colours()
    top, bottom, rows = [], [], []
    for qc, track, folder, near in zip(clean_qcs, tracks, registered, frames, strict=True):
        frame, folder = _registered([folder], near)
        points = read_landmarks(track, frame=frame)
        camera = face_camera(points, VIEW)
        mesh = _cleaned(qc, frame)
        vertices, texture = read_registered_frame(folder, frame)
        sequence = _sequence_of(folder)
        top.append(
            Panel(
                _render(mesh, camera),
                f"{sequence} frame {frame}",
                points=camera.project(points),
                point_colours=colours,
            )
        )
        bottom.append(Panel(_render_registered(vertices, mask, texture, camera), "registered"))
        rows.append(
            {
                "subject": subject,
                "sequence": sequence,
                "frame": frame,
                "cleaned_vertices": len(mesh.vertices),
                "registered_vertices": len(vertices),
            }
        )
    fig = panel_grid([top, bottom], panel_inches=2.6, title=f"subject {subject}")
    return save_figure(fig, png, pd.DataFrame(rows), csv)
