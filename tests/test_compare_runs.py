"""benchmarks/compare_runs.py: which table columns count as timing."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd

_SPEC = importlib.util.spec_from_file_location(
    "compare_runs", Path(__file__).parents[1] / "benchmarks" / "compare_runs.py"
)
compare_runs = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(compare_runs)


def test_cleaning_phase_seconds_are_timing_and_data_durations_are_not():
    for column in ("clean_s", "hole_fill_s", "repairs_s", "weld_and_face_checks_s", "total_s"):
        assert compare_runs.is_timing(column)
    assert compare_runs.is_timing("largest_component_and_orientation_s")
    assert compare_runs.is_timing("seconds") and compare_runs.is_timing("max_rss")
    for column in ("video_seconds", "mean_s", "fc_duration_s", "holes_filled", "frame"):
        assert not compare_runs.is_timing(column)


def test_a_qc_table_differing_in_phase_seconds_only_is_timing_only(tmp_path):
    base, new = tmp_path / "base", tmp_path / "new"
    for root, seconds in ((base, 0.011), (new, 0.013)):
        root.mkdir()
        table = pd.DataFrame({"frame": [0, 1], "holes_filled": [5, 4], "hole_fill_s": seconds})
        table.to_csv(root / "qc.csv", index=False)
    (base / "other.csv").write_text("frame,holes_filled\n0,5\n")
    (new / "other.csv").write_text("frame,holes_filled\n0,6\n")
    result = compare_runs.compare(base, new, set())
    assert result["timing only"] == [Path("qc.csv")]
    assert result["differ"] == [Path("other.csv")]
