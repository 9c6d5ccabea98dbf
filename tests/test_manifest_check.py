"""``fourdface manifest --check``: every problem of a data root at once (issue #33)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from check_roots import face_grid, face_landmarks, make_root, write_frame

from fourdface.cli import main
from fourdface.errors import CaptureFormatError
from fourdface.io.check import Problem, check_data_root, format_report
from fourdface.io.elan import write_eaf
from fourdface.io.landmarks import write_landmark_track
from fourdface.io.manifest import ID_PATTERN, read_manifest

PSYCH_A = "psych/A_D_closed_01"
PSYCH_P = "psych/p-07_ND_open_01"
CONV = "convo/Ap-07_1"


@pytest.fixture
def root(tmp_path) -> Path:
    return make_root(tmp_path / "rig")


def _edit_labels(root: Path, row: int, **values: str) -> None:
    path = root / "psych" / "labels.csv"
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    for column, value in values.items():
        table.loc[row, column] = value
    table.to_csv(path, index=False)


def _edit_manifest(root: Path, edit: Callable[[dict], None]) -> None:
    path = root / "manifest.yaml"
    data = yaml.safe_load(path.read_text())
    edit(data)
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def _rename_subject(data: dict) -> None:
    data["subjects"] = ["A", "p.07"]
    for entry in data["sequences"]:
        if entry["subject"] == "p-07":
            entry["subject"] = "p.07"


def _upside_down(root: Path) -> None:
    """The annotated sequence's landmarks turned 180 degrees about z (y down)."""
    turned = face_landmarks() * [-1, -1, 1]
    write_landmark_track(root / "annotations" / "psych" / "A_D_closed_01.csv", [0], turned[None])


def _facing_away(root: Path) -> None:
    """A sequence without annotation whose first frame is turned about y (looking -z)."""
    vertices, faces = face_grid()
    write_frame(
        root / CONV / "Ap-07_1_C2" / "frame_0001.obj", vertices * [-1, 1, -1], faces, ".png"
    )


def _in_metres(root: Path) -> None:
    vertices, faces = face_grid(0.001)
    write_frame(root / PSYCH_P / "frame_0001.obj", vertices, faces, ".JPG")


def _drop_frame(folder: Path, k: int) -> None:
    for suffix in (".obj", ".mtl", ".png"):
        (folder / f"frame_{k:04d}{suffix}").unlink()


#: Broken variants: what breaks, the file the check names (relative to the root), a
#: piece of its message, and whether only the deep check (the CLI's) finds it.
BROKEN = {
    "missing texture": (
        lambda r: (r / PSYCH_A / "frame_0003.png").unlink(),
        f"{PSYCH_A}/frame_0003.png",
        "missing: texture image",
        False,
    ),
    "missing JPG texture": (
        lambda r: (r / PSYCH_P / "frame_0004.JPG").unlink(),
        f"{PSYCH_P}/frame_0004.JPG",
        "missing: texture image",
        False,
    ),
    "missing MTL": (
        lambda r: (r / PSYCH_P / "frame_0002.mtl").unlink(),
        f"{PSYCH_P}/frame_0002.mtl",
        "missing: MTL file",
        False,
    ),
    "missing tier": (
        lambda r: write_eaf(
            r / CONV / "Ap-07_1_C2.eaf", {"Smile": []}, tiers=("Smile", "Frontchannel")
        ),
        f"{CONV}/Ap-07_1_C2.eaf",
        "missing tier(s) 'Backchannel'",
        False,
    ),
    "missing eaf": (
        lambda r: (r / CONV / "Ap-07_1_C1.eaf").unlink(),
        f"{CONV}/Ap-07_1_C1.eaf",
        "missing: the ELAN annotation of conversation 'Ap-07_1', side C1",
        False,
    ),
    "stray frame": (
        lambda r: write_frame(r / CONV / "Ap-07_1_C1" / "Take2_0003.obj", *face_grid(), ".png"),
        f"{CONV}/Ap-07_1_C1/Take2_0003.obj",
        "stray frame: Take2_0003.obj does not follow the frame-name pattern frame_<number>.obj",
        False,
    ),
    "gap": (
        lambda r: _drop_frame(r / CONV / "Ap-07_1_C2", 2),
        f"{CONV}/Ap-07_1_C2",
        "frames missing from frame_<number>.obj (numbers 1..4): 2;",
        False,
    ),
    "empty validated": (
        lambda r: _edit_labels(r, 1, validated=""),
        "psych/labels.csv:3",
        "validated is empty: fill in the FACS coder's verdict",
        False,
    ),
    "bad subject ID": (
        lambda r: _edit_manifest(r, _rename_subject),
        "manifest.yaml",
        f"subject 'p.07' cannot be a workflow wildcard or folder name: an ID is a letter or "
        f"digit, then letters, digits, '_' or '-' ({ID_PATTERN})",
        False,
    ),
    "wrong units": (
        _in_metres,
        f"{PSYCH_P}/frame_0001.obj",
        "the head is 0.2 units across, 0.2 mm with units: mm, unlike a head (80-600 mm) or "
        "the other sequences. That is m (x 1000 to mm): declare `units: m`",
        True,
    ),
    "upside-down face": (
        _upside_down,
        f"{PSYCH_A}/frame_0001.obj",
        "the annotation's landmarks put the face's up (eyes above the mouth) along -y",
        True,
    ),
    "face looking along -z": (
        _facing_away,
        f"{CONV}/Ap-07_1_C2/frame_0001.obj",
        "the mesh's area-weighted mean normal points along -z",
        True,
    ),
}


def _found(problems: list[Problem], root: Path, where: str, message: str) -> bool:
    path, _, line = where.partition(":")
    return any(
        p.path == root / path and message in p.message and str(p.line or "") == line
        for p in problems
    )


def test_a_good_root_passes(root) -> None:
    assert check_data_root(root, deep=True) == []
    report = format_report([], root, read_manifest(root))
    assert report == f"{root}: OK — 4 sequences, 16 frames"


@pytest.mark.parametrize("variant", list(BROKEN))
def test_each_broken_variant_is_named_with_its_path(root, variant: str) -> None:
    make, where, message, deep = BROKEN[variant]
    make(root)
    problems = check_data_root(root, deep=True)
    assert _found(problems, root, where, message), "\n".join(map(str, problems))
    # the planning check (no whole mesh read) finds all but the geometry's problems
    assert _found(check_data_root(root), root, where, message) is not deep


def test_every_problem_at_once(root) -> None:
    for make, *_ in BROKEN.values():
        make(root)
    problems = check_data_root(root, deep=True)
    for variant, (_, where, message, _) in BROKEN.items():
        assert _found(problems, root, where, message), variant
    report = format_report(problems, root, None).splitlines()
    assert report[:-1] == [str(p) for p in problems]
    assert report[-1] == f"{root}: {len(problems)} problems; fix them before running the workflow"
    # besides: the stray and the gap break their folders' frame counts, and the renamed
    # subject is not the labels' one; nothing else is named
    others = [
        p
        for p in problems
        if "the manifest says 4 frames" in p.message or "the manifest says 'p.07'" in p.message
    ]
    assert len(problems) == len(BROKEN) + len(others) and len(others) == 3


def test_conversations_without_any_elan_file_are_partial_data(root) -> None:
    """No .eaf at all: the conversations are not annotated (the workflow skips what needs
    their smiles); one .eaf missing beside the others is a broken root."""
    for eaf in root.glob("convo/*/*.eaf"):
        eaf.unlink()
    assert check_data_root(root) == []


def test_missing_labels(root) -> None:
    (root / "psych" / "labels.csv").unlink()
    [problem] = check_data_root(root)
    assert problem.path == root / "psych" / "labels.csv"
    assert problem.message.startswith("missing: the labels of the 2 psych sequences")


@pytest.mark.parametrize(
    ("row", "values", "message"),
    [
        (0, {"smile_type": "Duchenne"}, "smile_type must be one of D_closed, D_open, ND_closed"),
        (0, {"duchenne": "yes"}, "duchenne must be True or False, got 'yes'"),
        (1, {"open_mouth": "false"}, "smile_type ND_open means open_mouth True, but the row"),
        (1, {"n_frames": "5"}, "n_frames is 5; the manifest says 4"),
        (1, {"subject": "A"}, "has subject 'A'; the manifest says 'p-07'"),
        (1, {"sequence": "p-07_ND_open_02"}, "'p-07_ND_open_02' is not a psych sequence"),
    ],
)
def test_label_values_are_checked_per_line(root, row, values, message) -> None:
    _edit_labels(root, row, **values)
    problems = check_data_root(root)
    assert any(p.line == row + 2 and message in p.message for p in problems), problems


def test_labels_rows_and_columns(root) -> None:
    path = root / "psych" / "labels.csv"
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    table.iloc[[0]].to_csv(path, index=False)
    [problem] = check_data_root(root)
    assert problem.message == "no row for 1 psych sequence(s) of the manifest: p-07_ND_open_01"
    table.drop(columns=["validated", "fps"]).to_csv(path, index=False)
    [problem] = check_data_root(root)
    assert (problem.line, problem.message.split(";")[0]) == (1, "missing column(s) validated")


def test_ids_differing_only_in_case_and_every_manifest_problem(root) -> None:
    def edit(data: dict) -> None:
        data["sequences"][0]["annotated_frame"] = 9
        data["sequences"][1]["sequence"] = "a_d_closed_01"
        data["sequences"][2]["conversation"] = "Ap 07"

    _edit_manifest(root, edit)
    messages = [str(p) for p in check_data_root(root) if p.path == root / "manifest.yaml"]
    assert any("sequences[0]: annotated_frame 9 is outside" in m for m in messages)
    assert any("conversation 'Ap 07' cannot be a workflow wildcard" in m for m in messages)
    assert any(
        "psych sequences 'A_D_closed_01' and 'a_d_closed_01' differ only in case" in m
        for m in messages
    )
    # read outside the check, the first of them stops
    with pytest.raises(CaptureFormatError, match="annotated_frame 9"):
        read_manifest(root)


def test_an_unreadable_manifest_is_one_problem(root) -> None:
    (root / "manifest.yaml").write_text("format: fourdface-manifest/1\nfps: [\n")
    [problem] = check_data_root(root)
    assert problem.path == root / "manifest.yaml" and "not valid YAML" in problem.message


def test_annotations(root) -> None:
    folder = root / "annotations" / "psych"
    write_landmark_track(folder / "A_D_closed_01.csv", [2], face_landmarks()[None])
    write_landmark_track(folder / "A_D_closed_1.csv", [0], face_landmarks()[None])
    (folder / "p-07_ND_open_01.csv").write_text("frame,landmark,x,y,z\n0,nose_tip,0,0,0\n")
    problems = {p.path.name: p.message for p in check_data_root(root)}
    assert problems["A_D_closed_01.csv"].startswith("annotates frame(s) 2; an annotation is")
    assert problems["A_D_closed_1.csv"].startswith("annotates no psych sequence")
    assert "p-07_ND_open_01.csv" in problems


def test_a_root_in_metres_is_one_problem_on_the_manifest(tmp_path) -> None:
    root = make_root(tmp_path / "m", scale=0.001)
    [problem] = check_data_root(root, deep=True)
    assert problem.path == root / "manifest.yaml"
    assert problem.message == (
        "units: mm, but the first frames' heads are 0.2 units across (0.2 mm); a head is "
        "80-600 mm. That is m (x 1000 to mm): declare `units: m` in manifest.yaml"
    )
    _edit_manifest(root, lambda data: data.update(units="m"))
    assert check_data_root(root, deep=True) == []


def test_shared_material_and_texture(root) -> None:
    folder = root / PSYCH_A
    for k in range(1, 5):
        obj = folder / f"frame_{k:04d}.obj"
        obj.write_text(obj.read_text().replace(f"frame_{k:04d}.mtl", "shared.mtl"))
    (folder / "shared.mtl").write_text("newmtl skin\nmap_Kd textures/skin.png\n")
    assert [p.path for p in check_data_root(root)] == [folder / "textures" / "skin.png"]
    (folder / "textures").mkdir()
    (folder / "textures" / "skin.png").write_bytes((folder / "frame_0001.png").read_bytes())
    assert check_data_root(root) == []


def test_many_missing_files_are_summarised(root) -> None:
    folder = root / PSYCH_A
    for k in range(1, 5):
        (folder / f"frame_{k:04d}.png").unlink()
    [problem] = check_data_root(root)
    assert problem.path == folder
    assert problem.message.startswith("4 of 4 frames lack their texture image (frame_0001.png,")


def test_cli_check_exit_status(root, capsys) -> None:
    assert main(["manifest", str(root), "--check"]) == 0
    assert capsys.readouterr().out.strip() == f"{root}: OK — 4 sequences, 16 frames"
    (root / "psych" / "labels.csv").unlink()
    _upside_down(root)
    assert main(["manifest", str(root), "--check"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith(f"{root / 'psych' / 'labels.csv'}: missing: the labels")
    assert out[1].startswith(f"{root / PSYCH_A / 'frame_0001.obj'}: first frame: the annotation")
    assert out[2] == f"{root}: 2 problems; fix them before running the workflow"
    assert main(["manifest", "--check"]) == 2


def test_init_guesses_the_units_and_check_then_names_validated(tmp_path, capsys) -> None:
    root = make_root(tmp_path / "m", scale=0.001)
    (root / "manifest.yaml").unlink()
    (root / "psych" / "labels.csv").unlink()
    assert main(["manifest", "--init", str(root)]) == 0
    assert "units: m (guessed from a head 0.2 units across; check it)" in capsys.readouterr().out
    assert read_manifest(root).units == "m"
    # the stub's validated column is the user's to fill: --check says so, line by line
    assert main(["manifest", str(root), "--check"]) == 1
    out = capsys.readouterr().out
    assert out.count("validated is empty: fill in the FACS coder's verdict") == 2
    assert main(["manifest", "--init", str(root), "--force", "--units", "cm"]) == 0
    assert "units: cm\n" in capsys.readouterr().out
    assert read_manifest(root).units == "cm"


@pytest.mark.parametrize(
    ("extent", "units"), [(210.0, "mm"), (21.0, "cm"), (0.21, "m"), (5000.0, "mm"), (2.0, "cm")]
)
def test_guess_units(extent: float, units: str) -> None:
    from fourdface.io.manifest import guess_units

    assert guess_units(extent) == units


def test_planning_check_reads_no_whole_mesh(root) -> None:
    """A frame whose geometry is garbage after its header passes the planning check."""
    obj = root / PSYCH_A / "frame_0001.obj"
    obj.write_text(obj.read_text().replace("v 80 100 0", "v 80 x 0"))
    assert check_data_root(root) == []
    [problem] = check_data_root(root, deep=True)
    assert problem.path == obj and problem.line is not None
    assert np.isfinite(problem.line)
