"""The work tree's layout: one entry per file, filled the way the rules and stages fill it."""

from __future__ import annotations

from pathlib import Path

import pytest

from fourdface import layout


def test_a_template_fills_the_given_wildcards_and_keeps_the_others() -> None:
    assert layout.CLEAN_CHUNK.wildcards == ("dataset", "sequence", "chunk")
    partial = layout.CLEAN_CHUNK.path("work/tiny", dataset="psych", sequence="A_01")
    assert partial == Path("work/tiny/clean/psych/A_01/{chunk}")
    rows = [{"dataset": "convo", "sequence": "c_1_C2", "chunk": c} for c in ("0000", "0001")]
    assert layout.CLEAN_CHUNK.expand("w", rows) == [
        "w/clean/convo/c_1_C2/0000",
        "w/clean/convo/c_1_C2/0001",
    ]
    with pytest.raises(KeyError, match="subject"):
        layout.CLEAN_QC.path("w", subject="A")


def test_every_file_has_one_place_and_a_writer() -> None:
    entries = layout.entries()
    assert {"CLEAN_CHUNK", "CLEAN_QC", "TRACK", "SMILES", "MASK", "TRUTH"} <= set(entries)
    places = [(e.tree, e.template) for e in entries.values()]
    assert len(places) == len(set(places))
    assert all(e.writer and e.tree in ("data", "work", "results") for e in entries.values())
    table = layout.describe().splitlines()
    assert len(table) == 2 + len(entries)
    assert any("| `clean/{dataset}/{sequence}/qc.csv` | clean_qc |" in row for row in table)


def test_the_layout_document_lists_every_file() -> None:
    """docs/layout.md carries the table of :func:`layout.describe` (regenerate it there)."""
    document = (Path(__file__).parents[1] / "docs" / "layout.md").read_text()
    missing = [row for row in layout.describe().splitlines() if row not in document]
    assert not missing, f"docs/layout.md lacks {missing[:3]}"
