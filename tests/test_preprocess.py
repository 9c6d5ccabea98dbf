"""Pre-processing of raw frames: cleaned meshes with unified texture maps, QC, failures."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from synthetic_config import micro_raw

from fourdface.cli import main
from fourdface.config import Settings, resolve_config, synth_config
from fourdface.errors import CaptureFormatError, FourDFaceError
from fourdface.io.cleaned import cleaned_frame_paths, cleaned_frame_sources
from fourdface.io.manifest import Sequence
from fourdface.io.obj import read_obj
from fourdface.mesh import count_topology
from fourdface.stages.clean import clean_chunk, clean_qc, preprocess_chunk, sequence_qc
from fourdface.stages.synth import synth_frame
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest


@pytest.fixture(scope="module")
def config() -> dict:
    return resolve_config(micro_raw(), "micro")


@pytest.fixture(scope="module")
def settings(config) -> Settings:
    return Settings.from_mapping(config)


@pytest.fixture(scope="module")
def raw_frames(config, tmp_path_factory) -> list[Path]:
    """Four raw frames of a synthetic smile, with every defect kind possible."""
    out = tmp_path_factory.mktemp("raw")
    seq = plan_manifest(synth_config(config)).get("psych", "A_D_closed_01")
    identity = identity_for(seq.subject, config["seed"])
    track = expression_track(synth_config(config), sequence_scenario(synth_config(config), seq))
    for k in range(4):
        synth_frame(synth_config(config), seq, identity, track.at(k), k, out, out)
    return sorted(out.glob("*.obj"))


def _sample(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Nearest-texel colours at OBJ-convention uv (v up)."""
    h, w = image.shape[:2]
    cols = np.clip((uv[:, 0] * w).astype(int), 0, w - 1)
    rows = np.clip(((1.0 - uv[:, 1]) * h).astype(int), 0, h - 1)
    return image[rows, cols].astype(float)


def test_cleaned_frames_are_manifold_with_a_faithful_utm(settings, raw_frames, tmp_path) -> None:
    qc = preprocess_chunk(raw_frames, 0, tmp_path, clean=settings.clean, utm=settings.utm)
    assert qc["ok"].all()
    assert (tmp_path / "qc.csv").is_file()
    for k, raw_path in enumerate(raw_frames):
        raw = read_obj(raw_path)
        cleaned = read_obj(tmp_path / f"frame_{k:05d}.obj")
        counts = count_topology(cleaned)
        assert counts.components == 1
        assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
        assert counts.duplicate_vertices == counts.isolated_vertices == 0
        assert counts.boundary_loops >= 3  # eyes and mouth stay open
        # cleaning never adds or moves a vertex
        raw_positions = {tuple(p) for p in raw.vertices}
        assert all(tuple(p) in raw_positions for p in cleaned.vertices)
        assert len(cleaned.vertices) / count_topology(raw).unique_positions > 0.9
        # one uv per vertex, in the unit square, and the UTM shows what the atlas showed
        assert cleaned.vertex_uv() is not None
        assert cleaned.texcoords.min() >= 0 and cleaned.texcoords.max() <= 1
        raw_colour = _sample(raw.texture, raw.corner_uv.mean(axis=1))
        utm_colour = _sample(cleaned.texture, cleaned.corner_uv.mean(axis=1))
        common = _matching_faces(raw, cleaned)
        difference = np.abs(raw_colour[common[:, 0]] - utm_colour[common[:, 1]])
        assert np.median(difference) < 8  # of 255; atlas texels are coarser than the UTM's
        assert np.percentile(difference, 90) < 30


def _matching_faces(raw, cleaned) -> np.ndarray:
    """(k, 2) pairs of (raw face, cleaned face) with the same three positions."""

    def keys(mesh) -> dict[tuple, int]:
        corners = mesh.vertices[mesh.faces].round(9)
        return {tuple(sorted(map(tuple, c))): i for i, c in enumerate(corners)}

    raw_keys, clean_keys = keys(raw), keys(cleaned)
    return np.array([(raw_keys[k], i) for k, i in clean_keys.items() if k in raw_keys])


def test_a_failed_frame_is_recorded_and_replaced(settings, raw_frames, tmp_path) -> None:
    broken = tmp_path / "raw" / "broken.obj"
    broken.parent.mkdir()
    broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
    frames = [raw_frames[0], broken, raw_frames[2]]
    qc = preprocess_chunk(frames, 0, tmp_path / "0000", clean=settings.clean, utm=settings.utm)
    assert qc["ok"].tolist() == [True, False, True]
    assert "broken.obj:3" in qc.loc[1, "reason"]
    table = sequence_qc([tmp_path / "0000"])
    assert table["source_frame"].tolist() == [0, 0, 2]  # the nearer earlier frame (4.7)
    assert table["replaced"].tolist() == [False, True, False]
    assert table["source_chunk"].tolist() == ["0000"] * 3
    assert not (tmp_path / "0000" / "frame_00001.obj").exists()
    table.to_csv(tmp_path / "qc.csv", index=False)
    sources = cleaned_frame_sources(tmp_path / "qc.csv")
    assert sources["path"].tolist() == [tmp_path / "0000" / f"frame_0000{i}.obj" for i in (0, 0, 2)]


def test_clean_chunk_cleans_its_frames_of_the_sequence(settings, raw_frames, tmp_path) -> None:
    """The stage's chunk arithmetic: chunk 0001 of 2-frame chunks is frames 2 and 3, read
    from the sequence's folder in the data root; the QC table spans both chunks."""
    root = raw_frames[0].parent.parent
    seq = Sequence("psych", "A_D_closed_01", "A", 4, raw_frames[0].parent.name)
    chunks = [tmp_path / "clean" / c for c in ("0000", "0001")]
    utm = replace(settings.utm, size=64)
    table = clean_chunk(root, seq, "0001", 2, chunks[1], clean=settings.clean, utm=utm)
    assert table["frame"].tolist() == [2, 3] and table["raw"].tolist() == [
        "frame_00002.obj",
        "frame_00003.obj",
    ]
    assert sorted(p.name for p in chunks[1].glob("*.obj")) == ["frame_00002.obj", "frame_00003.obj"]
    clean_chunk(root, seq, "0000", 2, chunks[0], clean=settings.clean, utm=utm)
    qc = clean_qc(chunks, tmp_path / "clean" / "qc.csv")
    assert qc["chunk"].tolist() == ["0000", "0000", "0001", "0001"]
    paths = cleaned_frame_paths(tmp_path / "clean" / "qc.csv")
    assert paths == [chunks[k // 2] / f"frame_{k:05d}.obj" for k in range(4)]


def test_cleaned_frame_sources_names_a_bad_qc_table(tmp_path) -> None:
    qc = tmp_path / "qc.csv"
    with pytest.raises(CaptureFormatError, match="does not exist"):
        cleaned_frame_sources(qc)
    rows = {"frame": [0, 2], "source_frame": [0, 2], "source_chunk": ["0000", "0000"]}
    pd.DataFrame(rows).to_csv(qc, index=False)
    with pytest.raises(CaptureFormatError, match=r"qc\.csv.*without gaps"):
        cleaned_frame_sources(qc)
    pd.DataFrame({"frame": [0, 1]}).to_csv(qc, index=False)
    with pytest.raises(CaptureFormatError, match="source_chunk"):
        cleaned_frame_sources(qc)
    rows = {"frame": [0, 1], "source_frame": [None, None], "source_chunk": [None, None]}
    pd.DataFrame(rows).to_csv(qc, index=False)
    with pytest.raises(FourDFaceError, match="no frame of the sequence could be cleaned"):
        cleaned_frame_sources(qc)


def test_cli_inspect_and_clean(raw_frames, tmp_path, capsys) -> None:
    assert main(["inspect", str(raw_frames[0]), "--json"]) == 0
    counts = json.loads(capsys.readouterr().out)
    assert counts["duplicate_vertices"] > 0
    assert set(counts) >= {"components", "non_manifold_edges", "non_manifold_vertices"}
    out = tmp_path / "clean" / "frame.obj"
    report = tmp_path / "qc.json"
    args = ["clean", str(raw_frames[0]), "-o", str(out), "--utm-size", "128"]
    assert main([*args, "--report", str(report)]) == 0
    assert read_obj(out).texture.shape == (128, 128, 3)
    assert json.loads(report.read_text())["components"] == 1
    assert main(["inspect", str(tmp_path / "absent.obj")]) == 2
    assert "absent.obj" in capsys.readouterr().err


def test_cli_cleans_a_real_untextured_scan(meshmonk_face, tmp_path, capsys) -> None:
    out = tmp_path / "demo.obj"
    assert main(["clean", str(meshmonk_face), "-o", str(out)]) == 0
    assert "no texture" in capsys.readouterr().out
    counts = count_topology(read_obj(out))
    assert counts.components == 1
    assert counts.non_manifold_edges == counts.non_manifold_vertices == 0


def _in_metres(raw: Path, folder: Path) -> Path:
    """``raw`` with its ``v`` coordinates in metres (its MTL and atlas copied beside it)."""
    folder.mkdir(parents=True)
    lines = []
    for line in raw.read_text().splitlines():
        if line.startswith("v "):
            line = "v " + " ".join(repr(float(t) / 1000.0) for t in line.split()[1:])
        lines.append(line)
    for other in raw.parent.glob(f"{raw.stem}.*"):
        if other.suffix != ".obj":
            shutil.copy(other, folder / other.name)
    (folder / raw.name).write_text("\n".join(lines) + "\n")
    return folder / raw.name


def test_a_frame_in_metres_cleans_to_the_frame_in_millimetres(settings, raw_frames, tmp_path):
    """The rule's call, clean_chunk with the manifest's mm_per_unit: a raw frame stored in
    metres gives the cleaned frame of the same frame stored in mm (positions to float
    precision), in mm; the uv and topology are the same."""
    metres = _in_metres(raw_frames[0], tmp_path / "m" / "psych" / "A_01")
    mm = tmp_path / "mm" / "psych" / "A_01"
    mm.mkdir(parents=True)
    for other in raw_frames[0].parent.glob(f"{raw_frames[0].stem}.*"):
        shutil.copy(other, mm / other.name)
    seq = Sequence("psych", "A_01", "A", 1, "psych/A_01")
    utm = replace(settings.utm, size=64)
    out = {}
    for name, factor in (("mm", 1.0), ("m", 1000.0)):
        folder = tmp_path / f"clean_{name}"
        table = clean_chunk(
            tmp_path / name,
            seq,
            "0000",
            1,
            folder,
            clean=settings.clean,
            utm=utm,
            mm_per_unit=factor,
        )
        assert table["ok"].all()
        out[name] = read_obj(folder / "frame_00000.obj")
    assert read_obj(metres).vertices.max() < 1.0  # the file itself is in metres
    np.testing.assert_array_equal(out["m"].faces, out["mm"].faces)
    np.testing.assert_allclose(out["m"].vertices, out["mm"].vertices, rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["m"].texcoords, out["mm"].texcoords, rtol=0, atol=1e-9)
