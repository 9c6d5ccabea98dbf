"""What a data root supports (fourdface.supports): the mask subject, the data sets used,
experiment 1's data sets and the skip lines; and dry runs of `all` and `figures` on
partial data roots that plan and print their skip lines once."""

from __future__ import annotations

from pathlib import Path

import pytest
from check_roots import face_grid, write_frame
from test_workflow import dry_run, job_counts

from fourdface.config import load_config, synth_config
from fourdface.errors import ConfigError
from fourdface.io.elan import write_eaf
from fourdface.io.manifest import Manifest, Sequence, labels_stub, write_manifest
from fourdface.supports import NEEDS, data_support, mask_subject
from fourdface.synth import plan_manifest

PSYCH = [
    Sequence("psych", f"{s}_{t}_01", s, 20, f"psych/{s}_{t}_01") for s in "BA" for t in ("D", "ND")
]
CONVO = [
    Sequence("convo", f"AB_1_{c}", s, 40, f"convo/AB_1/AB_1_{c}", 20, "AB_1", c)
    for s, c in (("A", "C1"), ("B", "C2"))
]
HEADER = "fourdface: this data root supports part of the workflow; skipped:"


def make_root(
    base: Path, sequences: list[Sequence], *, labels: bool = True, elan: bool = True
) -> Path:
    """A data root that passes the planning check (fourdface.io.check): manifest.yaml,
    every frame as a small textured OBJ, labels and empty ELAN files with the CCDb tiers;
    subjects in the order B, A where both are present."""
    subjects = list(dict.fromkeys(s.subject for s in sequences))
    manifest = Manifest(fps=60, subjects=subjects, sequences=sequences, name=base.name)
    write_manifest(manifest, base)
    vertices, faces = face_grid()
    for s in sequences:
        (base / s.path).mkdir(parents=True, exist_ok=True)
        for k in range(s.n_frames):
            write_frame(base / s.path / f"frame_{k:05d}.obj", vertices, faces, ".png")
    if labels and manifest.select("psych"):
        table = labels_stub(manifest).assign(
            smile_type=lambda t: ["ND_closed" if "_ND_" in n else "D_closed" for n in t.sequence],
            duchenne=lambda t: t.smile_type.str.startswith("D_"),
            open_mouth=False,
            validated=True,
        )
        table.to_csv(base / "psych" / "labels.csv", index=False)
    if elan:
        for s in manifest.select("convo"):
            write_eaf(base / "convo" / s.conversation / f"{s.conversation}_{s.side}.eaf", {})
    return base


@pytest.mark.parametrize("preset", ["tiny", "default", "thesis"])
def test_synthetic_sets_support_everything_with_mask_subject_a(preset: str) -> None:
    support = data_support(plan_manifest(synth_config(load_config(preset=preset))))
    assert support.mask_subject == "A"  # thesis 7.2
    assert support.used == support.experiment1 == ("psych", "convo")
    assert all(support.supports(p) for p in NEEDS) and support.skipped(NEEDS) == []


def test_mask_subject_rule_and_override() -> None:
    manifest = Manifest(fps=60, subjects=["C", "B", "A"], sequences=CONVO + PSYCH)
    assert mask_subject(manifest) == "B"  # the first listed subject with a psych sequence
    assert mask_subject(manifest, "A") == "A"
    convo_only = Manifest(fps=60, subjects=["C", "B", "A"], sequences=CONVO)
    assert mask_subject(convo_only) == "B"  # C has no sequence; B has no psych: any
    # only the data sets used count where they have a sequence
    assert mask_subject(manifest, used=["convo"]) == "B"
    with pytest.raises(ConfigError) as err:
        mask_subject(manifest, "C")
    message = str(err.value)
    assert "'C' has no sequence" in message and "subjects are B, A" in message
    assert "--config 'register={mask_subject: B}'" in message


def test_data_sets_are_used_with_their_annotations(tmp_path: Path) -> None:
    root = make_root(tmp_path / "r", PSYCH + CONVO, labels=False)
    manifest = Manifest(fps=60, subjects=["B", "A"], sequences=PSYCH + CONVO)
    support = data_support(manifest, root)
    assert support.used == support.experiment1 == ("convo",)
    assert "psych/labels.csv is missing" in support.why_not("fig6_5_polynomial_fit")
    assert support.supports("experiment1") and support.supports("experiment3")
    assert not support.supports("experiment2")  # needs both data sets
    assert support.mask_subject == "B" and support.supports("fig5_22_reference_subject")
    assert [s.dataset for s in support.used_manifest(manifest).sequences] == ["convo"] * 2

    (root / "psych" / "labels.csv").write_text("subject,sequence\n")
    (root / "convo" / "AB_1" / "AB_1_C2.eaf").unlink()
    support = data_support(manifest, root)
    assert support.used == ("psych",)
    assert "1 of 2 files missing" in support.why_not("experiment3")
    assert "AB_1_C2.eaf" in support.why_not("experiment3")


def test_one_subject_cannot_leave_one_subject_out() -> None:
    manifest = Manifest(fps=60, subjects=["A"], sequences=PSYCH[2:])
    support = data_support(manifest)
    assert support.used == ("psych",) and support.experiment1 == ()
    assert not support.supports("experiment1")
    lines = support.skipped()
    assert lines[0] == (
        "experiment1 psych rows: leaving one subject out needs psych sequences of at least "
        "2 subjects; this data root has 1 (A)"
    )
    assert lines[1].startswith("experiment1 convo rows, experiment2, experiment3")
    assert support.supports("table7_1")  # with the posed smiles' row alone
    assert lines[1].endswith(": no conversations (convo sequences) in this data root")
    assert support.supports("fig5_21_registered_frames") and support.supports("fig4_2_x")


def test_a_mask_subject_without_used_sequences_skips_its_figures(tmp_path: Path) -> None:
    root = make_root(tmp_path / "r", PSYCH[:2] + CONVO, elan=False)
    manifest = Manifest(fps=60, subjects=["B", "A"], sequences=PSYCH[:2] + CONVO)
    support = data_support(manifest, root, mask="A")  # A: only a conversation
    assert support.used == ("psych",) and support.mask_subject == "A"
    assert "mask subject A has no sequence" in support.why_not("fig5_3_tracked_frames")
    assert support.supports("fig5_21_registered_frames")


CASES = {
    "psych_only": (PSYCH, {}, "no conversations (convo sequences) in this data root"),
    "convo_only": (CONVO, {}, "no posed smiles (psych sequences) in this data root"),
    "one_subject": (
        [s for s in PSYCH if s.subject == "A"],  # a conversation has two subjects
        {},
        "leaving one subject out needs psych sequences of at least 2 subjects",
    ),
    "no_elan": (PSYCH + CONVO, {"elan": False}, "no ELAN annotation of the conversations"),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("target", ["all", "figures"])
def test_partial_roots_plan_and_say_once_what_they_skip(repo, tmp_path, case, target) -> None:
    sequences, options, reason = CASES[case]
    root = make_root(tmp_path / case, sequences, **options)
    result = dry_run(repo, tmp_path / "work", target, data_root=str(root))
    output = result.stdout + result.stderr
    assert result.returncode == 0, output
    assert output.count(HEADER) == 1 and reason in output
    counts = job_counts(result.stdout)
    assert counts["registration_mask"] == 1 and counts["register_chunk"] >= 1
    assert "experiment2" not in counts and "study_design" not in counts
    if target == "all":  # experiment 1 on the data set with >= 2 subjects; 3 on convo
        assert counts.get("experiment1", 0) == (case != "one_subject")
        assert counts.get("experiment3", 0) == (case == "convo_only")
        assert counts["table7_1"] == 1  # with the rows of the data sets used


def test_full_root_skips_nothing(repo, tmp_path) -> None:
    root = make_root(tmp_path / "full", PSYCH + CONVO)
    result = dry_run(repo, tmp_path / "work", "all", data_root=str(root))
    assert result.returncode == 0, result.stdout + result.stderr
    assert HEADER not in result.stdout + result.stderr
    counts = job_counts(result.stdout)
    assert {"experiment1", "experiment2", "experiment3", "experiment4"} <= set(counts)
