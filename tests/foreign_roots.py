"""Data roots that look like what capture rigs and public data sets write, not like the
synthetic generator's own layout, for the integration tests (issue #33).

A root starts as the generator's layout, either generated for real at the `tiny` preset's
sizes (:func:`generated_root`: meshes, textures, annotations) or, for dry runs, planned
without generating (:func:`planned_root`: the generator's manifest, labels and ELAN files,
and one small template face per frame). :func:`make_foreign` then rewrites it as a
:class:`Variant` says:

- subject IDs with hyphens and in lower case (``A`` -> ``P-07``, ``B`` -> ``p-12``): the
  psych folders (``P-07_D_closed_01``), the conversations (``P-07_p-12_1``), their side
  folders and ELAN files, and the annotations;
- frames named as a rig names takes (``Take003_0001.obj``: 4 digits from 1, the take
  numbered over the root), each MTL and texture renamed with it and the OBJ's ``mtllib``
  and the MTL's ``map_Kd`` rewritten;
- JPEG textures (converted where the source has another format);
- coordinates in metres (every ``v`` line and annotation coordinate / 1000);
- only psych captures, a single subject, or no ``annotations/`` folder.

It writes neither ``manifest.yaml`` nor ``psych/labels.csv`` (and no ``truth/``): as a
user would, :func:`init_root` runs ``fourdface manifest --init`` and fills the labels stub
from the generator's labels; :func:`check_root` runs ``fourdface manifest ROOT --check``.
"""

from __future__ import annotations

import contextlib
import copy
import io
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pandas as pd
import yaml

from fourdface.cli import main
from fourdface.config import DEFAULT_CONFIG, resolve_config, synth_config
from fourdface.io.labels import write_labels
from fourdface.io.landmarks import write_landmark_track
from fourdface.io.manifest import (
    MM_PER_UNIT,
    Manifest,
    Sequence,
    obj_files,
    read_manifest,
    write_manifest,
)
from fourdface.landmarks.init import template_reference
from fourdface.stages.synth import generate_dataset, synth_conversation
from fourdface.synth import plan_manifest
from fourdface.synth.annotate import psych_labels

REPO = Path(__file__).resolve().parents[1]

#: Generator subject -> the foreign root's ID (hyphens, mixed case).
SUBJECT_IDS: dict[str, str] = {"A": "P-07", "B": "p-12", "C": "P-03", "D": "p-21"}
#: The label columns the tests fill from the generator's truth (the stub leaves
#: ``validated`` empty).
LABELS = ("smile_type", "duchenne", "open_mouth", "validated")


@dataclass(frozen=True)
class Variant:
    """How a foreign root differs from the generator's layout beyond what every foreign
    root has (the IDs of :data:`SUBJECT_IDS`, ``Take<NNN>_<MMMM>.obj`` frames, JPEG).

    Attributes
    ----------
    units
        ``"mm"`` (the generator's), ``"cm"`` or ``"m"`` (coordinates / 10 or / 1000).
    annotations
        Whether the root has its ``annotations/`` folder (else: automatic landmarks).
    datasets
        The data sets kept (``("psych",)``: psych only).
    only_subject
        Keep only this generator subject's captures (no conversation then).
    """

    units: str = "mm"
    annotations: bool = True
    datasets: tuple[str, ...] = ("psych", "convo")
    only_subject: str | None = None


#: Every transformation at once: what the slow test runs end to end.
COMBINED = Variant(units="m", annotations=False)


def tiny_config(**synth: Any) -> dict[str, Any]:
    """The resolved `tiny` configuration with ``synth`` keys overridden (a smaller set)."""
    raw = yaml.safe_load(DEFAULT_CONFIG.read_text())
    raw["presets"]["tiny"]["synth"].update(copy.deepcopy(synth))
    return resolve_config(raw, "tiny")


def generated_root(config: Mapping[str, Any], root: Path) -> Path:
    """The generator's data root of ``config`` written for real (meshes and textures)."""
    generate_dataset(synth_config(config), root)
    return root


def _template_frame(stem: str, vertices: np.ndarray, faces: np.ndarray) -> str:
    """An OBJ of ``vertices`` (mm) and ``faces``, textured by a planar ``vt`` of x and y."""
    uv = (vertices[:, :2] - vertices[:, :2].min(0)) / np.ptp(vertices[:, :2], axis=0)
    lines = [f"mtllib {stem}.mtl"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in vertices]
    lines += [f"vt {u:.4f} {v:.4f}" for u, v in uv]
    lines.append("usemtl material0")
    lines += ["f " + " ".join(f"{i + 1}/{i + 1}" for i in face) for face in faces]
    return "\n".join(lines) + "\n"


def _jpeg(size: int = 8) -> bytes:
    ok, data = cv2.imencode(".jpg", np.full((size, size, 3), (120, 140, 190), np.uint8))
    assert ok
    return data.tobytes()


def planned_root(config: Mapping[str, Any], root: Path) -> Path:
    """The generator's layout of ``config`` without its meshes, for dry runs: its manifest,
    labels and ELAN files (the generator's own writers), and per frame the same small face
    (the automatic landmarks' template, 84 vertices, in mm, y up, looking along +z) as an
    OBJ, MTL and 8 x 8 JPEG, annotated with the template's 28 landmarks."""
    manifest = plan_manifest(synth_config(config))
    write_manifest(manifest, root)
    (root / "psych").mkdir(parents=True, exist_ok=True)
    write_labels(root / "psych" / "labels.csv", psych_labels(synth_config(config)))
    for conv in sorted({s.conversation for s in manifest.select("convo")}):
        folder = root / "convo" / conv
        folder.mkdir(parents=True, exist_ok=True)
        synth_conversation(
            synth_config(config), conv, folder / f"{conv}_C1.eaf", folder / f"{conv}_C2.eaf"
        )
    texture = _jpeg()
    vertices, faces, landmarks = template_reference(resolution=12)
    for seq in manifest.sequences:
        frames = root / seq.path
        frames.mkdir(parents=True, exist_ok=True)
        for k in range(seq.n_frames):
            stem = f"frame_{k:05d}"
            (frames / f"{stem}.obj").write_text(_template_frame(stem, vertices, faces))
            (frames / f"{stem}.mtl").write_text(f"newmtl material0\nmap_Kd {stem}.jpg\n")
            (frames / f"{stem}.jpg").write_bytes(texture)
        annotation = root / "annotations" / seq.dataset / f"{seq.sequence}.csv"
        annotation.parent.mkdir(parents=True, exist_ok=True)
        write_landmark_track(annotation, [seq.annotated_frame], landmarks[None])
    return root


def _conversation_names(manifest: Manifest) -> dict[str, str]:
    """Generator conversation -> foreign name ``<first>_<second>_<session>``, where C1 is
    ``first`` in odd sessions and ``second`` in even ones (the thesis's rotation, 3.3)."""
    names = {}
    for conv in sorted({s.conversation for s in manifest.select("convo")}):
        sides = {s.side: s.subject for s in manifest.select("convo") if s.conversation == conv}
        session = int(conv.rsplit("_", 1)[1])
        first, second = (sides["C1"], sides["C2"])[:: 1 if session % 2 else -1]
        names[conv] = f"{SUBJECT_IDS[first]}_{SUBJECT_IDS[second]}_{session}"
    return names


def _kept(manifest: Manifest, variant: Variant) -> list[Sequence]:
    """The generator's sequences the variant keeps."""
    out = []
    for seq in manifest.sequences:
        if seq.dataset not in variant.datasets:
            continue
        if variant.only_subject is not None:
            if seq.dataset == "convo" or seq.subject != variant.only_subject:
                continue
        out.append(seq)
    return out


def _scaled(line: str, factor: float) -> str:
    """An OBJ ``v`` line with its coordinates divided by ``factor`` (colours kept)."""
    parts = line.split()
    xyz = [repr(float(p) / factor) for p in parts[1:4]]
    return " ".join(["v", *xyz, *parts[4:]])


_GENERATOR_COMMENT = "# written by fourdface"


def _copy_frame(obj: Path, out: Path, stem: str, factor: float) -> None:
    """One frame: OBJ (``mtllib`` renamed, ``v`` lines / ``factor``), MTL (``map_Kd``
    renamed) and texture (as JPEG) under ``out/<stem>.*``, without the generator's
    comment line."""
    lines, mtl = [], None
    for line in obj.read_text().splitlines():
        if line.startswith(_GENERATOR_COMMENT):
            continue
        if line.startswith("mtllib "):
            mtl = obj.parent / line.split(maxsplit=1)[1]
            line = f"mtllib {stem}.mtl"
        elif factor != 1.0 and line.startswith("v "):
            line = _scaled(line, factor)
        lines.append(line)
    (out / f"{stem}.obj").write_text("\n".join(lines) + "\n")
    if mtl is None:
        return
    material = []
    for line in mtl.read_text().splitlines():
        if line.startswith(_GENERATOR_COMMENT):
            continue
        if line.strip().startswith("map_Kd "):
            texture = mtl.parent / line.split(maxsplit=1)[1]
            target = out / f"{stem}.jpg"
            if texture.suffix.lower() in (".jpg", ".jpeg"):
                shutil.copyfile(texture, target)
            else:
                image = cv2.imread(str(texture), cv2.IMREAD_COLOR)
                assert image is not None, f"cannot read {texture}"
                cv2.imwrite(str(target), image, [cv2.IMWRITE_JPEG_QUALITY, 92])
            line = f"map_Kd {target.name}"
        material.append(line)
    (out / f"{stem}.mtl").write_text("\n".join(material) + "\n")


def make_foreign(source: Path, root: Path, variant: Variant) -> pd.DataFrame:
    """Write the foreign root ``root`` from the generator's layout at ``source``.

    Returns
    -------
    pandas.DataFrame
        The generator's labels of the kept psych sequences, subjects and sequences renamed
        (``psych/labels.csv``'s columns): what the user fills into the labels stub.
    """
    manifest = read_manifest(source)
    factor = MM_PER_UNIT[variant.units]
    conversations = _conversation_names(manifest)
    renamed: dict[str, str] = {}
    for take, seq in enumerate(_kept(manifest, variant), start=1):
        if seq.dataset == "psych":
            name = SUBJECT_IDS[seq.subject] + seq.sequence[len(seq.subject) :]
            folder = root / "psych" / name
        else:
            conv = conversations[seq.conversation]
            name = f"{conv}_{seq.side}"
            folder = root / "convo" / conv / name
            eaf = source / "convo" / seq.conversation / f"{seq.sequence}.eaf"
            text = eaf.read_text().replace(f"./{seq.sequence}/", f"./{name}/")
            (folder.parent / f"{name}.eaf").parent.mkdir(parents=True, exist_ok=True)
            (folder.parent / f"{name}.eaf").write_text(text)
        renamed[seq.sequence] = name
        folder.mkdir(parents=True)
        for k, obj in enumerate(obj_files(source / seq.path)):
            _copy_frame(obj, folder, f"Take{take:03d}_{k + 1:04d}", factor)
        annotation = source / "annotations" / seq.dataset / f"{seq.sequence}.csv"
        if variant.annotations and annotation.is_file():
            table = pd.read_csv(annotation)
            table[["x", "y", "z"]] = table[["x", "y", "z"]] / factor
            out = root / "annotations" / seq.dataset / f"{name}.csv"
            out.parent.mkdir(parents=True, exist_ok=True)
            table.to_csv(out, index=False, float_format="%.10g")
    labels = pd.read_csv(source / "psych" / "labels.csv", dtype=str, keep_default_na=False)
    labels = labels[labels["sequence"].isin(renamed)].copy()
    labels["sequence"] = labels["sequence"].map(renamed)
    labels["subject"] = labels["subject"].map(SUBJECT_IDS)
    return labels.reset_index(drop=True)


def cli(*args: str) -> tuple[int, str]:
    """``fourdface ARGS`` in this process (this checkout's package); exit status and
    stdout + stderr."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        try:
            status = main(list(args))
        except SystemExit as exc:  # argparse
            status = int(exc.code or 0)
    return status, out.getvalue()


def init_root(root: Path, labels: pd.DataFrame, *, fps: int) -> Manifest:
    """``fourdface manifest --init ROOT`` as a user runs it on ``root`` (the units guessed
    from the heads' size), then the labels stub filled in from ``labels`` (:data:`LABELS`,
    matched by sequence), as the user does next. Returns the manifest ``--init`` wrote."""
    # conversations ``P-07_p-12_1`` parse by the default rule (the psych subjects' names)
    status, output = cli("manifest", "--init", str(root), "--fps", str(fps))
    assert status == 0, output
    written = read_manifest(root)
    stub_path = root / "psych" / "labels.csv"
    if written.select("psych"):
        stub = pd.read_csv(stub_path, dtype=str, keep_default_na=False)
        truth = labels.set_index("sequence")
        assert sorted(stub["sequence"]) == sorted(truth.index), "the stub lists other sequences"
        for column in LABELS:
            stub[column] = stub["sequence"].map(truth[column])
        stub.to_csv(stub_path, index=False)
    return written


def check_root(root: Path) -> tuple[int, str]:
    """``fourdface manifest ROOT --check``: exit status and output."""
    return cli("manifest", str(root), "--check")


def snakemake(workdir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Snakemake on this checkout's Snakefile in ``workdir`` (empty: no earlier output
    shortens the plan), with the checkout's configuration."""
    workdir.mkdir(parents=True, exist_ok=True)
    cmd = [
        sys.executable, "-m", "snakemake",
        "--snakefile", str(REPO / "Snakefile"),
        "--directory", str(workdir),
        "--configfile", str(REPO / "config" / "config.yaml"),
        *args,
    ]  # fmt: skip
    return subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout)


def planned_outputs(stdout: str) -> list[str]:
    """Every output path a dry run (``snakemake -n``) lists."""
    paths = []
    for line in stdout.splitlines():
        match = re.match(r"\s+output: (.*)$", line)
        if match:
            paths += [p.strip() for p in match[1].split(",")]
    return paths


def job_counts(stdout: str) -> dict[str, int]:
    """The "Job stats" table of a dry run, as {rule: count}."""
    rows = (line.split() for line in stdout.splitlines())
    return {r[0]: int(r[1]) for r in rows if len(r) == 2 and r[1].isdigit()}
