"""Small data roots of a capture rig's layout, written by hand, for the data-root check.

:func:`make_root` writes a root the check passes: two psych sequences (subjects ``A``
and ``p-07``, a hyphen and lower case), one conversation, per-frame OBJ + MTL + texture
(PNG, and JPG for one sequence), ``psych/labels.csv``, both ELAN files and an annotation.
A frame is a 160 x 200 mm face-sized grid in the xy-plane, y up, its triangles facing +z.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fourdface.io.elan import write_eaf
from fourdface.io.landmarks import LANDMARK_NAMES, write_landmark_track
from fourdface.io.manifest import Manifest, Sequence, labels_stub, write_manifest
from fourdface.io.texture import write_texture

N_FRAMES = 4

#: The sequences of :func:`make_root`, with their texture suffix.
SEQUENCES = (
    (Sequence("psych", "A_D_closed_01", "A", N_FRAMES, "psych/A_D_closed_01"), ".png"),
    (Sequence("psych", "p-07_ND_open_01", "p-07", N_FRAMES, "psych/p-07_ND_open_01"), ".JPG"),
    (
        Sequence(
            "convo", "Ap-07_1_C1", "A", N_FRAMES, "convo/Ap-07_1/Ap-07_1_C1", 2, "Ap-07_1", "C1"
        ),
        ".png",
    ),
    (
        Sequence(
            "convo", "Ap-07_1_C2", "p-07", N_FRAMES, "convo/Ap-07_1/Ap-07_1_C2", 2, "Ap-07_1", "C2"
        ),
        ".png",
    ),
)


def face_grid(scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices ``(9, 3)`` (a 3 x 3 grid, 160 x 200 units times ``scale``, z = 0) and
    triangles ``(8, 3)`` wound counter-clockwise seen from +z."""
    x, y = np.meshgrid([-80.0, 0.0, 80.0], [-100.0, 0.0, 100.0])
    vertices = np.column_stack([x.ravel(), y.ravel(), np.zeros(9)]) * scale
    faces = []
    for r in range(2):
        for c in range(2):
            a = 3 * r + c
            faces += [(a, a + 1, a + 4), (a, a + 4, a + 3)]
    return vertices, np.array(faces)


def write_frame(obj: Path, vertices: np.ndarray, faces: np.ndarray, texture_suffix: str) -> None:
    """One frame as 3dMD writes it: ``<stem>.obj``, ``<stem>.mtl``, ``<stem><suffix>``."""
    stem = obj.stem
    lines = ["# a test frame", f"mtllib {stem}.mtl"]
    lines += [f"v {x:g} {y:g} {z:g}" for x, y, z in vertices]
    lines += [f"vt {(x + 80) / 160:g} {(y + 100) / 200:g}" for x, y, _ in face_grid()[0]]
    lines.append("usemtl skin")
    lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in faces]
    obj.write_text("\n".join(lines) + "\n")
    obj.with_suffix(".mtl").write_text(f"newmtl skin\nmap_Kd {stem}{texture_suffix}\n")
    write_texture(obj.with_name(stem + texture_suffix), np.full((4, 4, 3), 128, np.uint8))


def face_landmarks(scale: float = 1.0) -> np.ndarray:
    """``(28, 3)`` landmarks of an upright face looking along +z (eyes at y = 40, the
    nose tip 30 in front of them, the lips at y = -30, the chin at y = -60)."""
    points = np.zeros((len(LANDMARK_NAMES), 3))
    for i, name in enumerate(LANDMARK_NAMES):
        side = -1.0 if name.endswith("_r") or "_r_" in name else 1.0
        if name.startswith("eye"):
            points[i] = (side * 30, 40, 0)
        elif name == "nose_tip":
            points[i] = (0, 0, 30)
        elif name.startswith("nose"):
            points[i] = (side * 15, 5, 15)
        elif name.startswith("lip"):
            points[i] = (side * 20 * ("mid" not in name), -30, 10)
        else:
            points[i] = (0, -60, 5)
    return points * scale


def make_root(root: Path, *, scale: float = 1.0, units: str = "mm") -> Path:
    """Write the data root the check passes (coordinates times ``scale``)."""
    vertices, faces = face_grid(scale)
    for seq, suffix in SEQUENCES:
        folder = root / seq.path
        folder.mkdir(parents=True)
        for k in range(1, N_FRAMES + 1):
            write_frame(folder / f"frame_{k:04d}.obj", vertices, faces, suffix)
    manifest = Manifest(
        fps=60,
        subjects=["A", "p-07"],
        sequences=[s for s, _ in SEQUENCES],
        name="rig",
        units=units,
    )
    write_manifest(manifest, root)
    labels = labels_stub(manifest)
    labels["validated"] = ["True", "false"]
    labels.to_csv(root / "psych" / "labels.csv", index=False)
    for side in ("C1", "C2"):
        write_eaf(root / "convo" / "Ap-07_1" / f"Ap-07_1_{side}.eaf", {"Smile": [(0, 40, "")]})
    annotation = root / "annotations" / "psych" / "A_D_closed_01.csv"
    annotation.parent.mkdir(parents=True)
    write_landmark_track(annotation, [0], face_landmarks(scale)[None])
    return root
