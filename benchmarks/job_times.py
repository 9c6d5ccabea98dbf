"""Where a workflow run's time went: its jobs' benchmark files summed per stage.

    python benchmarks/job_times.py RUN [--preset default]

``RUN`` is the folder a default run was started in (its ``logs/<preset>/benchmark/``
holds one ``.tsv`` per job, written by the rules' ``benchmark:``), or a run folder
``runs/<name>`` (its ``logs/benchmark/``; ``--preset`` does not apply). Prints one
Markdown row per rule: jobs, wall minutes (the sum of the jobs' ``s``), CPU minutes as
Snakemake recorded them (``cpu_time``), and the largest peak memory (``max_rss``, MB).

Snakemake's ``cpu_time`` is a lower bound. It is the CPU time of the job's processes at
the last sample, and Snakemake samples a job every 0.5 s for its first 15 s and then every
30 s (``snakemake.benchmark``), so a long job's last up to 30 s go uncounted. ``s`` is
exact: it is measured around the job. For a single-threaded job that had a core to itself,
``s`` is its CPU time; on a machine running more jobs than cores it is an upper bound.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd


def job_table(benchmarks: Path) -> pd.DataFrame:
    """One row per job: ``rule`` (the folder or file name under ``benchmarks``), ``s``,
    ``cpu_time`` (s) and ``max_rss`` (MB)."""
    rows = []
    for path in sorted(benchmarks.rglob("*.tsv")):
        record = pd.read_csv(path, sep="\t").iloc[-1]
        rule = path.relative_to(benchmarks).parts[0].removesuffix(".tsv")
        rows.append(
            {
                "rule": rule,
                "s": float(record["s"]),
                "cpu_time": pd.to_numeric(record["cpu_time"], errors="coerce"),
                "max_rss": pd.to_numeric(record["max_rss"], errors="coerce"),
            }
        )
    if not rows:
        raise SystemExit(f"{benchmarks}: no benchmark files")
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--preset", default="default")
    args = parser.parse_args()
    own = args.run / "logs" / "benchmark"  # a run folder, runs/<name> (fourdface.runs)
    jobs = job_table(own if own.is_dir() else args.run / "logs" / args.preset / "benchmark")
    table = (
        jobs.groupby("rule")
        .agg(
            jobs=("s", "size"),
            wall_min=("s", "sum"),
            cpu_min=("cpu_time", "sum"),
            peak_mb=("max_rss", "max"),
        )
        .sort_values("wall_min", ascending=False)
    )
    table[["wall_min", "cpu_min"]] /= 60.0
    print("| rule | jobs | wall min (sum of s) | CPU min (cpu_time) | peak MB |")
    print("|---|---|---|---|---|")
    for rule, row in table.iterrows():
        print(
            f"| {rule} | {int(row.jobs)} | {row.wall_min:.1f} | {row.cpu_min:.1f} "
            f"| {row.peak_mb:.0f} |"
        )
    print(
        f"| all | {len(jobs)} | {jobs['s'].sum() / 60:.1f} | "
        f"{jobs['cpu_time'].sum() / 60:.1f} | {jobs['max_rss'].max():.0f} |"
    )


if __name__ == "__main__":
    main()
