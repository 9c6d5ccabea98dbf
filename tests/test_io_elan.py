"""Tests of ELAN .eaf reading and writing (fourdface.io.elan)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pympi
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fourdface.errors import CaptureFormatError
from fourdface.io.elan import (
    ANNOTATION_COLUMNS,
    CCDB_TIERS,
    Annotation,
    conversation_eaf_paths,
    frame_to_ms,
    ms_to_frame,
    read_eaf,
    write_eaf,
)

# One or more annotations on every CCDb tier, each tier's times distinct from the others'.
ANNOTATIONS = {
    tier: [(1000 * i + 17, 1000 * i + 250 + i, f"{tier} value"), (1000 * i + 250 + i, 99_000, "")]
    for i, tier in enumerate(CCDB_TIERS)
}
ANNOTATIONS["Smile"].append((99_500, 100_001, "ünïcode & <xml> chars"))


def test_ccdb_tiers_are_the_eighteen_of_the_thesis() -> None:
    assert len(CCDB_TIERS) == len(set(CCDB_TIERS)) == 18
    assert CCDB_TIERS[:2] == ("Frontchannel", "Backchannel")
    assert CCDB_TIERS[-1] == "Other"


def test_round_trip_keeps_every_tier_time_and_value(tmp_path: Path) -> None:
    path = write_eaf(tmp_path / "conv_C1.eaf", ANNOTATIONS, media_url="file:///data/conv.mp4")
    eaf = read_eaf(path)
    assert eaf.tiers == CCDB_TIERS
    assert eaf.media == ("file:///data/conv.mp4",)
    for tier, rows in ANNOTATIONS.items():
        assert eaf.annotations(tier) == [Annotation(tier, *row) for row in sorted(rows)]


def test_round_trip_through_the_tidy_table(tmp_path: Path) -> None:
    first = read_eaf(write_eaf(tmp_path / "a.eaf", ANNOTATIONS))
    table = first.to_frame()
    assert tuple(table.columns) == ANNOTATION_COLUMNS
    assert table["start_ms"].dtype == np.int64
    assert len(table) == sum(len(rows) for rows in ANNOTATIONS.values())
    second = read_eaf(write_eaf(tmp_path / "b.eaf", table.sample(frac=1.0, random_state=0)))
    assert second.by_tier == first.by_tier


def test_written_file_is_an_eaf_document_with_all_tiers_even_empty(tmp_path: Path) -> None:
    path = write_eaf(tmp_path / "empty.eaf", {"Smile": [(0, 10, "")]}, author="tester")
    assert path.read_bytes().startswith(b"<?xml")
    root = ET.parse(path).getroot()
    assert root.tag == "ANNOTATION_DOCUMENT"
    assert root.get("AUTHOR") == "tester"
    assert [t.get("TIER_ID") for t in root.iter("TIER")] == list(CCDB_TIERS)
    eaf = read_eaf(path)
    assert eaf.annotations("Backchannel") == []
    assert eaf.media == ()


def test_overwriting_leaves_no_backup_file(tmp_path: Path) -> None:
    write_eaf(tmp_path / "a.eaf", {})
    write_eaf(tmp_path / "a.eaf", {"Laugh": [(5, 6, "x")]})
    assert [p.name for p in tmp_path.iterdir()] == ["a.eaf"]
    assert read_eaf(tmp_path / "a.eaf").annotations("Laugh") == [Annotation("Laugh", 5, 6, "x")]


def test_media_path_becomes_file_url(tmp_path: Path) -> None:
    eaf = read_eaf(write_eaf(tmp_path / "a.eaf", {}, media_url=tmp_path / "video.mp4"))
    assert eaf.media == ((tmp_path / "video.mp4").absolute().as_uri(),)


def test_numpy_integer_times_are_accepted(tmp_path: Path) -> None:
    eaf = read_eaf(write_eaf(tmp_path / "a.eaf", {"Smile": [(np.int64(3), np.int32(9), "")]}))
    assert eaf.annotations("Smile") == [Annotation("Smile", 3, 9, "")]


def test_missing_tier_names_file_tier_and_existing_tiers(tmp_path: Path) -> None:
    path = write_eaf(tmp_path / "few.eaf", {}, tiers=("Smile", "Laugh"))
    eaf = read_eaf(path)
    with pytest.raises(CaptureFormatError, match="'Head Nodding'") as info:
        eaf.annotations("Head Nodding")
    message = str(info.value)
    assert str(path) in message and "'Smile', 'Laugh'" in message
    assert info.value.element == "Head Nodding"
    with pytest.raises(CaptureFormatError, match="'Agree', 'Frontchannel'"):
        eaf.require_tiers("Smile", "Agree", "Frontchannel")
    eaf.require_tiers("Smile", "Laugh")


def test_extra_tiers_are_read_and_written_when_listed(tmp_path: Path) -> None:
    tiers = (*CCDB_TIERS, "Interesting-Backchannel")
    path = write_eaf(tmp_path / "a.eaf", {"Interesting-Backchannel": [(1, 2, "")]}, tiers=tiers)
    assert read_eaf(path).tiers == tiers


def test_annotation_for_unlisted_tier_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match="'Smiles'") as info:
        write_eaf(tmp_path / "a.eaf", {"Smiles": [(0, 10, "")]})
    assert info.value.element == "Smiles"
    assert not (tmp_path / "a.eaf").exists()


@pytest.mark.parametrize(
    ("rows", "match"),
    [
        ([(0, 100, ""), (50, 150, "")], "0-100 ms and 50-150 ms overlap"),
        ([(200, 300, ""), (0, 250, "")], "0-250 ms and 200-300 ms overlap"),
        ([(10, 10, "")], "10-10 ms must satisfy"),
        ([(20, 10, "")], "20-10 ms must satisfy"),
        ([(-5, 10, "")], "-5-10 ms must satisfy"),
        ([(0.5, 10, "")], "integer milliseconds"),
        ([(0, 10, None)], "expected a string"),
        ([(0, 10)], "not a \\(start_ms, end_ms, value\\) triple"),
    ],
)
def test_invalid_annotations_are_refused_on_write(
    tmp_path: Path, rows: list[tuple[object, ...]], match: str
) -> None:
    with pytest.raises(CaptureFormatError, match=match) as info:
        write_eaf(tmp_path / "a.eaf", {"Smile": rows})
    assert info.value.element == "Smile"


def test_touching_annotations_are_fine(tmp_path: Path) -> None:
    eaf = read_eaf(write_eaf(tmp_path / "a.eaf", {"Smile": [(10, 20, "b"), (0, 10, "a")]}))
    assert [a.value for a in eaf.annotations("Smile")] == ["a", "b"]


def _eaf_with_times(path: Path, tier: str, slots: list[tuple[int, int]]) -> Path:
    """A hand-written EAF whose ``tier`` has one annotation per (start, end) pair."""
    times = "".join(
        f'<TIME_SLOT TIME_SLOT_ID="ts{2 * i + 1}" TIME_VALUE="{s}"/>'
        f'<TIME_SLOT TIME_SLOT_ID="ts{2 * i + 2}" TIME_VALUE="{e}"/>'
        for i, (s, e) in enumerate(slots)
    )
    annotations = "".join(
        f'<ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a{i + 1}" '
        f'TIME_SLOT_REF1="ts{2 * i + 1}" TIME_SLOT_REF2="ts{2 * i + 2}">'
        "<ANNOTATION_VALUE>v</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>"
        for i in range(len(slots))
    )
    path.write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ANNOTATION_DOCUMENT AUTHOR="" DATE="2014-01-01T00:00:00+00:00" FORMAT="2.7" '
        'VERSION="2.7" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
        'xsi:noNamespaceSchemaLocation="http://www.mpi.nl/tools/elan/EAFv2.7.xsd">'
        '<HEADER MEDIA_FILE="" TIME_UNITS="milliseconds"/>'
        f"<TIME_ORDER>{times}</TIME_ORDER>"
        f'<TIER LINGUISTIC_TYPE_REF="default-lt" TIER_ID="{tier}">{annotations}</TIER>'
        '<LINGUISTIC_TYPE GRAPHIC_REFERENCES="false" LINGUISTIC_TYPE_ID="default-lt" '
        'TIME_ALIGNABLE="true"/>'
        "</ANNOTATION_DOCUMENT>",
        encoding="utf-8",
    )
    return path


def test_hand_written_eaf_is_read(tmp_path: Path) -> None:
    eaf = read_eaf(_eaf_with_times(tmp_path / "a.eaf", "Smile", [(40, 90), (0, 30)]))
    assert eaf.tiers == ("Smile",)
    assert eaf.annotations("Smile") == [
        Annotation("Smile", 0, 30, "v"),
        Annotation("Smile", 40, 90, "v"),
    ]


def test_child_tiers_take_their_times_from_the_parent(tmp_path: Path) -> None:
    eaf = pympi.Elan.Eaf()
    eaf.add_tier("Utterance")
    eaf.add_annotation("Utterance", 100, 400, "u")
    eaf.add_linguistic_type("assoc", constraints="Symbolic_Association", timealignable=False)
    eaf.add_tier("Verbal", ling="assoc", parent="Utterance")
    eaf.add_ref_annotation("Verbal", "Utterance", 200, "hello")
    eaf.to_file(tmp_path / "nested.eaf")
    read = read_eaf(tmp_path / "nested.eaf")
    assert read.annotations("Verbal") == [Annotation("Verbal", 100, 400, "hello")]


def test_overlap_in_file_names_file_tier_and_times(tmp_path: Path) -> None:
    path = _eaf_with_times(tmp_path / "bad.eaf", "Head Shake", [(0, 500), (400, 900)])
    with pytest.raises(CaptureFormatError, match="0-500 ms and 400-900 ms overlap") as info:
        read_eaf(path)
    assert info.value.path == path and info.value.element == "Head Shake"
    assert "[Head Shake]" in str(info.value)


def test_zero_length_annotation_in_file_is_refused(tmp_path: Path) -> None:
    path = _eaf_with_times(tmp_path / "bad.eaf", "Smile", [(300, 300)])
    with pytest.raises(CaptureFormatError, match="300-300 ms"):
        read_eaf(path)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"this is not xml", "not well-formed XML"),
        (b"<ANNOTATION_DOCUMENT><unclosed></ANNOTATION_DOCUMENT>", "not well-formed XML"),
        (b"", "not well-formed XML"),
        (b"<?xml version='1.0'?><svg/>", "root element is <svg>"),
        (b"<ANNOTATION_DOCUMENT><TIER/></ANNOTATION_DOCUMENT>", "not a valid ELAN document"),
    ],
)
def test_malformed_file_is_a_capture_format_error(
    tmp_path: Path, content: bytes, match: str
) -> None:
    path = tmp_path / "broken.eaf"
    path.write_bytes(content)
    with pytest.raises(CaptureFormatError, match=match) as info:
        read_eaf(path)
    assert info.value.path == path


def test_malformed_xml_reports_the_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.eaf"
    path.write_text("<ANNOTATION_DOCUMENT>\n<TIER>\n</ANNOTATION_DOCUMENT>\n")
    with pytest.raises(CaptureFormatError) as info:
        read_eaf(path)
    assert info.value.line == 3


def test_missing_file_is_a_capture_format_error(tmp_path: Path) -> None:
    with pytest.raises(CaptureFormatError, match="cannot read"):
        read_eaf(tmp_path / "absent.eaf")


def test_conversation_eaf_paths(tmp_path: Path) -> None:
    folder = tmp_path / "conv03"
    folder.mkdir()
    write_eaf(folder / "conv03_C1.eaf", {})
    with pytest.raises(CaptureFormatError, match=r"conv03_C2\.eaf") as info:
        conversation_eaf_paths(tmp_path, "conv03")
    assert "conv03_C1.eaf" not in info.value.problem
    write_eaf(folder / "conv03_C2.eaf", {})
    assert conversation_eaf_paths(tmp_path, "conv03") == (
        folder / "conv03_C1.eaf",
        folder / "conv03_C2.eaf",
    )
    with pytest.raises(CaptureFormatError, match=r"conv04_C1\.eaf, conv04_C2\.eaf"):
        conversation_eaf_paths(tmp_path, "conv04")


def test_ms_to_frame_floors_into_half_open_frames() -> None:
    ms = np.array([0, 16, 17, 33, 34, 1000, 59_999])
    np.testing.assert_array_equal(ms_to_frame(ms, 60), [0, 0, 1, 1, 2, 60, 3599])
    assert ms_to_frame(50, 60) == 3  # exactly the start of frame 3 belongs to frame 3
    assert ms_to_frame(49, 60) == 2
    assert ms_to_frame(np.int64(100), 10).dtype == np.int64


def test_frame_to_ms_is_the_first_millisecond_of_the_frame() -> None:
    np.testing.assert_array_equal(frame_to_ms([0, 1, 2, 3, 60], 60), [0, 17, 34, 50, 1000])
    assert frame_to_ms(np.arange(6).reshape(2, 3), 25).shape == (2, 3)


@given(
    frame=st.integers(0, 2_000_000),
    fps=st.sampled_from([10.0, 20.0, 24.0, 25.0, 29.97, 30.0, 59.94, 60.0, 120.0]),
)
def test_frame_to_ms_inverts_ms_to_frame(frame: int, fps: float) -> None:
    ms = frame_to_ms(frame, fps)
    assert ms_to_frame(ms, fps) == frame
    assert ms_to_frame(ms - 1, fps) == frame - 1


@pytest.mark.parametrize("fps", [0, -60, float("nan")])
def test_bad_fps_is_refused(fps: float) -> None:
    with pytest.raises(ValueError, match="fps"):
        ms_to_frame(10, fps)
    with pytest.raises(ValueError, match="fps"):
        frame_to_ms(10, fps)


def test_table_without_required_columns_is_refused(tmp_path: Path) -> None:
    table = pd.DataFrame({"tier": ["Smile"], "start": [0], "end_ms": [5], "value": [""]})
    with pytest.raises(CaptureFormatError, match="start_ms"):
        write_eaf(tmp_path / "a.eaf", table)


def test_fixed_date_makes_the_file_byte_reproducible(tmp_path: Path) -> None:
    annotations = {"Smile": [(0, 1200, "smile")]}
    date = "2014-05-20T10:00:00+01:00"
    first = write_eaf(tmp_path / "a.eaf", annotations, date=date).read_bytes()
    second = write_eaf(tmp_path / "b.eaf", annotations, date=date).read_bytes()
    assert first == second
    assert date.encode() in first
