"""Whether two workflow run folders hold the same results, outside timing.

    python benchmarks/compare_runs.py BASE NEW [--ignore logs benchmarks .snakemake]

``BASE`` and ``NEW`` are run folders (for example ``runs/synthetic-tiny-seed0`` of two
checkouts that ran the same targets). Every file under one is looked for under the other
at the same relative path; files that are byte-identical pass. A CSV or TSV table that
differs passes as *timing only* when it is equal after dropping its timing columns
(:func:`is_timing`: those in :data:`TIMING` or ``--timing``, and every other name ending in
``_s`` or ``seconds`` outside :data:`DURATIONS`: the seconds a step took, the cleaning's
per-phase CPU seconds, memory peaks); anything else
that differs is listed. The folders in ``--ignore`` (Snakemake's logs and benchmark
tables, which hold times and paths) are not compared. Exits 1 when a file differs or is
missing from one side, so a refactor that claims unchanged behaviour can be checked.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
from pathlib import Path

import pandas as pd

TIMING = frozenset(
    {"seconds", "seconds_mean", "total_s", "clean_s", "s", "h:m:s", "cpu_time", "max_rss"}
    | {"max_vms", "max_uss", "max_pss", "io_in", "io_out", "mean_load"}
)
"""Column names of the workflow's tables that hold how long a step took (the QC tables'
seconds, Snakemake's benchmark columns); ``--timing`` adds more."""
DURATIONS = frozenset(
    {"video_seconds", "mean_s", "sd_s", "min_s", "max_s"}
    | {"psych_duration_s", "fc_duration_s", "bc_duration_s"}
)
"""Column names ending in ``_s`` or ``seconds`` that hold durations of the data (a
stimulus video's length, Table 7.1's sequence lengths, the synthetic set's planned
durations): results, not timing."""


def is_timing(column: object, timing: frozenset[str] = TIMING) -> bool:
    """Whether a table column holds how long a step took: a name in ``timing``, or any
    name ending in ``_s`` or ``seconds`` (the cleaning QC's ``clean_s``, ``hole_fill_s``,
    ``repairs_s``, ...) that is not one of :data:`DURATIONS`."""
    name = str(column)
    if name in timing:
        return True
    return name.endswith(("_s", "seconds")) and name not in DURATIONS


def files_under(root: Path, ignore: set[str]) -> set[Path]:
    """Relative paths of the plain files under ``root``, outside the ``ignore`` folders."""
    return {
        p.relative_to(root)
        for p in root.rglob("*")
        if p.is_file() and not (set(p.relative_to(root).parts[:-1]) & ignore)
    }


def timing_only(first: Path, second: Path, timing: frozenset[str]) -> bool:
    """Whether two tables are equal once their timing columns are dropped."""
    sep = "\t" if first.suffix == ".tsv" else ","
    try:
        a, b = pd.read_csv(first, sep=sep), pd.read_csv(second, sep=sep)
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError):
        return False
    if list(a.columns) != list(b.columns):
        return False
    kept = [c for c in a.columns if not is_timing(c, timing)]
    if len(kept) == len(a.columns):
        return False
    return a[kept].equals(b[kept])


def compare(
    base: Path, new: Path, ignore: set[str], timing: frozenset[str] = TIMING
) -> dict[str, list[Path]]:
    """``{"identical", "timing only", "differ", "only in base", "only in new"}`` -> paths."""
    a, b = files_under(base, ignore), files_under(new, ignore)
    out: dict[str, list[Path]] = {
        "identical": [],
        "timing only": [],
        "differ": [],
        "only in base": sorted(a - b),
        "only in new": sorted(b - a),
    }
    for rel in sorted(a & b):
        if filecmp.cmp(base / rel, new / rel, shallow=False):
            out["identical"].append(rel)
        elif rel.suffix in (".csv", ".tsv") and timing_only(base / rel, new / rel, timing):
            out["timing only"].append(rel)
        else:
            out["differ"].append(rel)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("base", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--ignore", nargs="*", default=["logs", "benchmarks", ".snakemake"])
    parser.add_argument("--timing", nargs="*", default=[], help="more timing column names")
    args = parser.parse_args()
    result = compare(args.base, args.new, set(args.ignore), TIMING | set(args.timing))
    for kind, paths in result.items():
        print(f"{kind}: {len(paths)}")
        if kind != "identical":
            for path in paths:
                print(f"    {path}")
    bad = result["differ"] or result["only in base"] or result["only in new"]
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
