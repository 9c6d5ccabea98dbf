"""``fourdface clean``, ``track`` and ``register`` on a folder of one sequence's frames,
writing the workflow's layout without its data root, manifest or work tree (issue #33)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from synthetic_config import micro_raw

from fourdface.cli import main
from fourdface.config import resolve_config, synth_config
from fourdface.io.landmarks import inter_ocular_distance, read_landmark_track, write_landmark_track
from fourdface.io.obj import read_obj
from fourdface.io.registered import read_registered_frame, registered_frame_paths
from fourdface.landmarks.server import remote_hint
from fourdface.mesh import count_topology
from fourdface.mesh.surface import closest_surface_points
from fourdface.stages.synth import synth_frame
from fourdface.synth import face
from fourdface.synth.generate import expression_track, sequence_scenario
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest

N_FRAMES = 4
CHUNK = 3  # two chunk folders: frames 0-2 and 3


@pytest.fixture(scope="module")
def capture(tmp_path_factory) -> dict[str, Path | np.ndarray]:
    """A folder of four raw frames of a synthetic smile (600 vertices), the exact
    landmarks of every frame, frame 0's as an annotation file, and a configuration file
    of chunks of 3 frames at small UTM and registered-texture sizes."""
    root = tmp_path_factory.mktemp("capture")
    raw = micro_raw()
    raw["presets"]["micro"].update(
        chunk_frames=CHUNK, utm={"size": 256}, register={"texture_size": 32}
    )
    configfile = root / "config.yaml"
    configfile.write_text(yaml.safe_dump(raw))
    config = resolve_config(raw, "micro")
    seq = plan_manifest(synth_config(config)).get("psych", "A_D_closed_01")
    identity = identity_for(seq.subject, config["seed"])
    expressions = expression_track(
        synth_config(config), sequence_scenario(synth_config(config), seq)
    )
    frames, truth = root / "raw", root / "truth"
    frames.mkdir()
    truth.mkdir()
    for k in range(N_FRAMES):
        synth_frame(synth_config(config), seq, identity, expressions.at(k), k, frames, truth)
    points = np.stack([face.landmarks(identity, expressions.at(k)) for k in range(N_FRAMES)])
    write_landmark_track(root / "annotation.csv", [0], points[:1])
    return {"root": root, "raw": frames, "truth": points, "configfile": configfile}


def _options(capture) -> list[str]:
    return ["--configfile", str(capture["configfile"]), "--preset", "micro"]


@pytest.fixture(scope="module")
def cleaned(capture) -> Path:
    """``fourdface clean RAW_DIR -o OUT_DIR`` run once."""
    out = capture["root"] / "clean"
    assert main(["clean", str(capture["raw"]), "-o", str(out), *_options(capture)]) == 0
    return out


def test_clean_writes_the_workflows_clean_folder_of_a_sequence(capture, cleaned, capsys) -> None:
    assert sorted(p.name for p in cleaned.iterdir()) == ["0000", "0001", "qc.csv"]
    for chunk, frames in (("0000", range(3)), ("0001", range(3, 4))):
        names = {p.name for p in (cleaned / chunk).iterdir()}
        suffixes = (".obj", ".mtl", ".png")
        assert names == {"qc.csv"} | {f"frame_{k:05d}{s}" for k in frames for s in suffixes}
        assert pd.read_csv(cleaned / chunk / "qc.csv")["frame"].tolist() == list(frames)
    qc = pd.read_csv(cleaned / "qc.csv", dtype={"chunk": str, "source_chunk": str})
    assert qc["frame"].tolist() == list(range(N_FRAMES))
    assert qc["chunk"].tolist() == ["0000"] * 3 + ["0001"]
    assert qc["ok"].all() and (qc["source_frame"] == qc["frame"]).all()
    assert qc["raw"].tolist() == [f"frame_{k:05d}.obj" for k in range(N_FRAMES)]
    for k, chunk in enumerate(qc["chunk"]):
        mesh = read_obj(cleaned / chunk / f"frame_{k:05d}.obj")
        counts = count_topology(mesh)
        assert counts.components == 1
        assert counts.non_manifold_edges == counts.non_manifold_vertices == 0
        assert mesh.texture is not None and mesh.texture.shape[:2] == (256, 256)


def test_clean_shows_progress_and_reads_frames_in_natural_order(capture, tmp_path, capsys) -> None:
    raw = tmp_path / "raw"
    raw.mkdir()
    for k, name in ((0, "take_2"), (1, "take_10")):  # natural order: 2 before 10
        for suffix in (".obj", ".mtl", ".bmp"):
            source = capture["raw"] / f"frame_{k:05d}{suffix}"
            text = source.read_bytes().replace(f"frame_{k:05d}".encode(), name.encode())
            (raw / f"{name}{suffix}").write_bytes(text)
    out = tmp_path / "clean"
    assert main(["clean", str(raw), "-o", str(out), *_options(capture)]) == 0
    captured = capsys.readouterr()
    assert "2 frames cleaned, 0 failed" in captured.out
    assert "fourdface clean: frame 0: ok" in captured.err
    assert "fourdface clean: frame 1: ok" in captured.err
    assert pd.read_csv(out / "qc.csv")["raw"].tolist() == ["take_2.obj", "take_10.obj"]


def test_clean_reads_a_folder_in_metres_into_mm(capture, cleaned, tmp_path) -> None:
    """`--units m`: the same frames written in metres clean to the mm frames' meshes."""
    raw = tmp_path / "raw"
    shutil.copytree(capture["raw"], raw)
    for path in raw.glob("*.obj"):
        lines = path.read_text().splitlines()
        for i, line in enumerate(lines):
            if line.startswith("v "):
                lines[i] = "v " + " ".join(f"{float(x) / 1000:.12g}" for x in line.split()[1:])
        path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "clean"
    assert main(["clean", str(raw), "-o", str(out), "--units", "m", *_options(capture)]) == 0
    for k, chunk in ((0, "0000"), (3, "0001")):
        name = f"{chunk}/frame_{k:05d}.obj"
        ours, theirs = (read_obj(d / name, load_texture=False) for d in (out, cleaned))
        np.testing.assert_array_equal(ours.faces, theirs.faces)
        np.testing.assert_allclose(ours.vertices, theirs.vertices, atol=1e-6)


def test_a_frame_that_fails_is_replaced_and_tracked_on(capture, tmp_path, capsys) -> None:
    raw = tmp_path / "raw"
    shutil.copytree(capture["raw"], raw)
    (raw / "frame_00001.obj").write_text("v 0 0 0\nf 1 2 3\n")  # a face of absent vertices
    out = tmp_path / "clean"
    assert main(["clean", str(raw), "-o", str(out), *_options(capture)]) == 0
    captured = capsys.readouterr()
    assert "1 failed and replaced" in captured.out
    assert "fourdface clean: warning: frame 1 failed" in captured.err
    qc = pd.read_csv(out / "qc.csv", keep_default_na=False)
    assert qc["ok"].tolist() == [True, False, True, True]
    assert qc.loc[1, "source_frame"] in (0, 2) and "frame_00001.obj" in qc.loc[1, "reason"]
    track = tmp_path / "track.csv"
    argv = ["track", str(out), "--annotation", str(capture["root"] / "annotation.csv")]
    assert main([*argv, "-o", str(track), *_options(capture)]) == 0
    assert read_landmark_track(track)[0].tolist() == list(range(N_FRAMES))


def test_clean_refuses_what_a_folder_cannot_hold(capture, tmp_path, capsys) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["clean", str(empty), "-o", str(tmp_path / "o")]) == 2
    assert f"{empty}: holds no *.obj frame" in capsys.readouterr().err
    assert main(["clean", str(capture["raw"]), "-o", str(tmp_path / "o"), "--no-utm"]) == 2
    assert "are for one OBJ" in capsys.readouterr().err
    longer = tmp_path / "longer"
    (longer / "0007").mkdir(parents=True)  # a chunk of an earlier run of more frames
    assert main(["clean", str(capture["raw"]), "-o", str(longer), *_options(capture)]) == 2
    assert "holds chunk folder(s) 0007 of an earlier, longer run" in capsys.readouterr().err


def test_track_a_clean_folder_from_an_annotation_or_automatically(
    capture, cleaned, tmp_path, capsys
) -> None:
    truth = capture["truth"]
    iod = inter_ocular_distance(truth[0])
    given = tmp_path / "given.csv"
    argv = ["track", str(cleaned), "--annotation", str(capture["root"] / "annotation.csv")]
    assert main([*argv, "-o", str(given), *_options(capture)]) == 0
    assert "28 landmarks x 4 frames from frame 0" in capsys.readouterr().out
    frames, points, _ = read_landmark_track(given)
    assert frames.tolist() == list(range(N_FRAMES))
    error = np.linalg.norm(points - truth, axis=2).mean(axis=1) / iod
    # measured 1.4 % IOD on the annotated frame (snapped onto the noisy scan), 3.2 % at most
    assert error[0] < 0.03 and error.max() < 0.08

    auto = tmp_path / "auto" / "track.csv"
    assert main(["track", str(cleaned), "-o", str(auto), *_options(capture)]) == 0
    out = capsys.readouterr().out
    annotation = auto.with_name("track_annotation.csv")
    assert f"{annotation}: frame 0's landmarks, placed automatically" in out
    assert pd.read_csv(auto.with_name("track_init.csv"))["init_reference"][0] == "template face"
    frames, points, _ = read_landmark_track(annotation)
    assert frames.tolist() == [0]
    assert np.linalg.norm(points[0] - truth[0], axis=1).mean() / iod < 0.08  # measured 3.9 %
    assert read_landmark_track(auto)[0].tolist() == list(range(N_FRAMES))


def test_register_a_clean_folder_into_the_workflows_chunk_folders(
    capture, cleaned, tmp_path, capsys
) -> None:
    track = tmp_path / "track.csv"
    annotation = capture["root"] / "annotation.csv"
    argv = ["track", str(cleaned), "--annotation", str(annotation), "-o", str(track)]
    assert main([*argv, *_options(capture)]) == 0
    mask, out = tmp_path / "mask.obj", tmp_path / "register"
    argv = ["register", str(cleaned), "--landmarks", str(track), "--method", "tps"]
    argv += ["--mask", str(mask), "--annotation", str(annotation), "-o", str(out)]
    assert main([*argv, *_options(capture)]) == 0
    captured = capsys.readouterr()
    assert "4 of 4 frames registered" in captured.out
    assert "fourdface register: chunk 0001: 1 of 1 frames registered" in captured.err
    assert mask.is_file() and mask.with_name("mask_landmarks.csv").is_file()  # cut from frame 0
    assert sorted(p.name for p in out.iterdir()) == ["0000", "0001"]
    listed = registered_frame_paths(sorted(out.iterdir()))
    assert [k for k, _, _ in listed] == list(range(N_FRAMES))
    n_mask = len(read_obj(mask, load_texture=False).vertices)
    for k, npz, _ in listed:
        vertices, texture = read_registered_frame(npz.parent, k)
        assert vertices.shape == (n_mask, 3) and texture.shape == (32, 32, 3)
        frame = read_obj(cleaned / ("0000" if k < CHUNK else "0001") / f"frame_{k:05d}.obj")
        _, distance = closest_surface_points(vertices, frame.vertices, frame.faces)
        assert distance.max() < 1e-3  # on the cleaned frame's surface (float32)


def test_annotate_tells_how_to_reach_a_remote_machine(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["annotate", "--help"])
    assert "ssh -L 8765:localhost:8765" in " ".join(capsys.readouterr().out.split())
    assert "ssh -L 9123:localhost:9123 HOST" in remote_hint(9123)
