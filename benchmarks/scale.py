"""What a thesis-size run costs on a cluster: per-frame cost of each stage, projected.

Measures, at a preset's sizes (``thesis``: ~30,000-vertex frames, 2048² BMP atlases,
1024² UTMs), on a sample of frames of the first psych sequence, for each stage that
exists (``STAGES``; a later stage plugs in by adding a :class:`Stage` under its name):

* CPU and wall seconds per frame, each stage in its own fresh process on one core;
* the stage process's peak resident memory (``ru_maxrss``): what a job of its rule
  needs (``mem_mb``), and the same process's resident memory after its imports.

It projects, from the planned job graph of the preset (``plan_manifest``: jobs per rule,
frames per job) and the thesis's own frame counts (135,000 cleaned frames; 18,255 frames
in the experiments), the jobs and core-hours of each stage and the wall time on a
cluster of N cores (longest-processing-time list scheduling of the stage's jobs, each
job costing its frames' seconds plus a fixed per-job overhead for the scheduler and
Snakemake's start inside the job). Run from the repository root::

    python benchmarks/scale.py --frames 3 [--preset thesis] [--cores 16 64 256 1024]

It pins itself to one CPU and sets the BLAS/OpenMP/llvmpipe thread counts to 1, so a
stage's seconds are one core's. Prints Markdown tables.
"""

from __future__ import annotations

import os

for _var in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "LP_NUM_THREADS",  # Mesa llvmpipe rasterizer threads (the UTM rendering)
):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import datetime  # noqa: E402
import heapq  # noqa: E402
import math  # noqa: E402
import multiprocessing  # noqa: E402
import pickle  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Mapping  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

from fourdface.config import load_config, synth_config  # noqa: E402
from fourdface.io.manifest import Manifest, Sequence, chunks, frame_name  # noqa: E402

# Frame counts of the thesis's data (3.3, 4.7, 7.1).
THESIS_CLEANED_FRAMES = 135_000
THESIS_EXPERIMENT_FRAMES = 18_255


# --------------------------------------------------------------------------- stages
#
# A stage function does one frame ``k`` of the sample: it reads what the stage before it
# left in ``work`` (a folder shared by the stages of one benchmark run) and writes its
# own outputs there, as the stage's workflow job would.


def _first_psych(config: Mapping[str, Any]) -> Sequence:
    from fourdface.synth.plan import plan_manifest

    return plan_manifest(synth_config(config)).select("psych")[0]


# Per-sequence set-up of the synthetic generator (identity, expression track), done once
# per process as a synth_psych_sequence job does it once per sequence.
_SYNTH_SEQUENCE: dict[str, tuple[Sequence, Any, Any]] = {}


def synth_frame(config: Mapping[str, Any], work: Path, k: int) -> None:
    """Generate raw frame ``k`` (OBJ, MTL, atlas, truth) of the first psych sequence."""
    from fourdface.stages.synth import synth_frame
    from fourdface.synth import generate
    from fourdface.synth.identity import identity_for

    if "seq" not in _SYNTH_SEQUENCE:
        seq = _first_psych(config)
        _SYNTH_SEQUENCE["seq"] = (
            seq,
            identity_for(seq.subject, config["seed"]),
            generate.expression_track(
                synth_config(config), generate.sequence_scenario(synth_config(config), seq)
            ),
        )
    seq, identity, track = _SYNTH_SEQUENCE["seq"]
    (work / "raw").mkdir(exist_ok=True)
    synth_frame(synth_config(config), seq, identity, track.at(k), k, work / "raw", work / "raw")


def clean_frame(config: Mapping[str, Any], work: Path, k: int) -> None:
    """Read raw frame ``k`` and clean it (thesis 4.2-4.4); the cleaned mesh is pickled."""
    from fourdface.io.obj import read_obj
    from fourdface.mesh import clean_frame as clean

    mesh = read_obj(work / "raw" / f"{frame_name(k)}.obj")
    c = config["clean"]
    cleaned = clean(
        mesh,
        small_component_fraction=c["small_component_fraction"],
        uv_perimeter_threshold_scale=c["uv_perimeter_threshold_scale"],
        hole_filling=c["hole_filling"],
        reject_self_intersecting_fills=c["reject_self_intersecting_fills"],
    )
    (work / "clean").mkdir(exist_ok=True)
    state = (cleaned.vertices, cleaned.faces, cleaned.atlas_corner_uv, mesh.texture_path)
    (work / "clean" / f"{frame_name(k)}.pkl").write_bytes(pickle.dumps(state))


def utm_frame(config: Mapping[str, Any], work: Path, k: int) -> None:
    """Flatten cleaned frame ``k``, render its UTM (4.5) and write the cleaned OBJ + PNG."""
    from fourdface.io.obj import write_obj
    from fourdface.io.texture import read_texture
    from fourdface.mesh.capture import CaptureMesh
    from fourdface.utm import make_utm

    vertices, faces, corner_uv, atlas_path = pickle.loads(
        (work / "clean" / f"{frame_name(k)}.pkl").read_bytes()
    )
    utm = make_utm(
        vertices,
        faces,
        corner_uv,
        read_texture(atlas_path),
        size=config["utm"]["size"],
        weights=config["utm"]["weights"],
    )
    out = CaptureMesh(
        vertices=vertices,
        faces=faces,
        texcoords=utm.uv,
        face_texcoords=faces,
        texture=utm.image,
        material="utm",
    )
    write_obj(out, work / "clean" / f"{frame_name(k)}.obj", texture_format="png")


@dataclass(frozen=True)
class Stage:
    """A pipeline stage as the benchmark measures and projects it.

    Attributes
    ----------
    run
        ``run(config, work, k)``: do frame ``k``; a module-level function (it runs in a
        fresh process).
    rule
        The workflow rule whose jobs do this stage; stages of one rule share its jobs.
    per
        ``"chunk"`` (one job per ``chunk_frames`` frames of a sequence) or
        ``"sequence"`` (one job per sequence).
    frames
        ``"cleaned"`` (the stage runs on every captured frame: 135,000 in the thesis) or
        ``"experiment"`` (only on the experiments' frames: 18,255).
    """

    run: Callable[[Mapping[str, Any], Path, int], None]
    rule: str
    per: str
    frames: str


# In pipeline order: each stage reads what the stages before it wrote.
STAGES: dict[str, Stage] = {
    "synth": Stage(
        synth_frame,
        rule="synth_psych_sequence + synth_convo_side",
        per="sequence",
        frames="cleaned",
    ),
    "clean": Stage(clean_frame, rule="clean_chunk", per="chunk", frames="cleaned"),
    "utm": Stage(utm_frame, rule="clean_chunk", per="chunk", frames="cleaned"),
}


# --------------------------------------------------------------------------- measuring


def _rss_mb() -> float:
    """Peak resident memory of this process so far, MB (Linux: ru_maxrss in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _worker(name: str, preset: str, work: str, frames: list[int], queue: Any) -> None:
    """Run stage ``name`` on ``frames`` in this (fresh) process; report to ``queue``."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    config = load_config(preset=preset)
    stage = STAGES[name]
    # The first frame also pays the process's one-off costs (imports, GL context,
    # per-sequence set-up): reported apart, and left out of the per-frame mean when the
    # sample has more frames.
    base_mb = _rss_mb()
    rows = []
    for k in frames:
        cpu, wall = time.process_time(), time.perf_counter()
        stage.run(config, Path(work), k)
        rows.append((k, time.process_time() - cpu, time.perf_counter() - wall))
    queue.put({"stage": name, "rows": rows, "base_mb": base_mb, "peak_mb": _rss_mb()})


def measure(preset: str, names: list[str], n_frames: int) -> dict[str, dict[str, float]]:
    """Per stage: mean CPU and wall seconds per frame, peak and base memory, MB."""
    seq = _first_psych(load_config(preset=preset))
    step = max(1, seq.n_frames // n_frames)
    frames = [(i * step) % seq.n_frames for i in range(n_frames)]
    context = multiprocessing.get_context("spawn")  # no inherited memory: honest peaks
    results = {}
    with tempfile.TemporaryDirectory() as work:
        for name in names:
            queue = context.Queue()
            process = context.Process(target=_worker, args=(name, preset, work, frames, queue))
            process.start()
            report = queue.get()
            process.join()
            if process.exitcode != 0:
                raise RuntimeError(f"stage {name}: worker exited with {process.exitcode}")
            rows = report["rows"]
            first = rows[0]
            rows = rows[1:] or rows
            results[name] = {
                "first_s": first[2],
                "cpu_s": sum(r[1] for r in rows) / len(rows),
                "wall_s": sum(r[2] for r in rows) / len(rows),
                "peak_mb": report["peak_mb"],
                "base_mb": report["base_mb"],
            }
            print(
                f"# {name}: frames {frames}, cpu s {[round(r[1], 3) for r in rows]}, "
                f"wall s {[round(r[2], 3) for r in rows]}, peak {report['peak_mb']:.0f} MB",
                flush=True,
            )
    return results


# --------------------------------------------------------------------------- projecting


def job_frames(manifest: Manifest, per: str, chunk_frames: int) -> list[int]:
    """Frames of every job of a rule that runs ``per`` chunk or sequence."""
    if per == "sequence":
        return [s.n_frames for s in manifest.sequences]
    sizes = []
    for s in manifest.sequences:
        n = len(chunks(s.n_frames, chunk_frames))
        sizes += [chunk_frames] * (n - 1) + [s.n_frames - chunk_frames * (n - 1)]
    return sizes


def makespan(durations: list[float], cores: int) -> float:
    """Wall time of independent jobs on ``cores`` one-core slots (LPT list scheduling)."""
    slots = [0.0] * min(cores, len(durations))
    heapq.heapify(slots)
    for d in sorted(durations, reverse=True):
        heapq.heappush(slots, heapq.heappop(slots) + d)
    return max(slots, default=0.0)


def project(
    preset: str,
    measured: dict[str, dict[str, float]],
    cores: list[int],
    overhead_s: float,
) -> tuple[list[dict[str, Any]], dict[str, dict[int, float]]]:
    """Rows per rule (jobs, seconds per job, core-hours); wall hours per rule and core count."""
    from fourdface.synth.plan import plan_manifest

    config = load_config(preset=preset)
    manifest = plan_manifest(synth_config(config))
    rules: dict[str, dict[str, Any]] = {}
    for name, m in measured.items():
        stage = STAGES[name]
        rule = rules.setdefault(
            stage.rule,
            {"rule": stage.rule, "stages": [], "per": stage.per, "frames": stage.frames, "s": 0},
        )
        rule["stages"].append(name)
        rule["s"] += m["cpu_s"]
        rule["peak_mb"] = max(rule.get("peak_mb", 0.0), m["peak_mb"])
    rows = []
    stage_durations = []
    for rule in rules.values():
        sizes = job_frames(manifest, rule["per"], config["chunk_frames"])
        durations = [n * rule["s"] + overhead_s for n in sizes]
        basis = THESIS_CLEANED_FRAMES if rule["frames"] == "cleaned" else THESIS_EXPERIMENT_FRAMES
        # Per-sequence jobs: the thesis's 141 sequences as planned; per-chunk jobs scale
        # with the frames.
        thesis_jobs = (
            len(sizes)
            if rule["per"] == "sequence"
            else math.ceil(len(sizes) * basis / manifest.n_frames)
        )
        rows.append(
            {
                **rule,
                "planned_frames": manifest.n_frames,
                "planned_jobs": len(sizes),
                "job_s_mean": sum(durations) / len(durations),
                "job_s_max": max(durations),
                "planned_core_h": sum(durations) / 3600,
                "thesis_frames": basis,
                "thesis_jobs": thesis_jobs,
                "thesis_core_h": (basis * rule["s"] + thesis_jobs * overhead_s) / 3600,
            }
        )
        stage_durations.append(durations)
    # Wall hours per rule on each core count; rules run one after another (each needs
    # the one before), so the run's wall time is their sum.
    wall = {
        r["rule"]: {n: makespan(d, n) / 3600 for n in cores}
        for r, d in zip(rows, stage_durations, strict=True)
    }
    return rows, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3, help="sample frames per stage")
    parser.add_argument("--preset", default="thesis")
    parser.add_argument("--stages", nargs="+", default=list(STAGES), choices=list(STAGES))
    parser.add_argument("--cores", type=int, nargs="+", default=[16, 64, 256, 1024])
    parser.add_argument(
        "--job-overhead-s",
        type=float,
        default=20.0,
        help="seconds per cluster job beyond its frames (queueing, Snakemake's start)",
    )
    args = parser.parse_args()
    started = datetime.datetime.now(datetime.UTC)
    load = os.getloadavg()
    measured = measure(args.preset, args.stages, args.frames)
    rows, wall = project(args.preset, measured, args.cores, args.job_overhead_s)
    print(
        f"\n{started:%Y-%m-%d %H:%M} UTC, {platform.node()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}, preset {args.preset}, {args.frames} frames, "
        f"load average {load[0]:.2f} before, {os.getloadavg()[0]:.2f} after\n"
    )
    print("| stage | CPU s/frame | wall s/frame | first frame wall s | peak MB | MB at start |")
    print("|---|---|---|---|---|---|")
    for name, m in measured.items():
        print(
            f"| {name} | {m['cpu_s']:.3f} | {m['wall_s']:.3f} | {m['first_s']:.2f} "
            f"| {m['peak_mb']:.0f} | {m['base_mb']:.0f} |"
        )
    print(
        "\n| rule (stages) | jobs planned | frames planned | s/job mean (max) "
        "| core-h planned | thesis frames | thesis jobs | thesis core-h | peak MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['rule']} ({', '.join(r['stages'])}) | {r['planned_jobs']:,} "
            f"| {r['planned_frames']:,} | {r['job_s_mean']:.0f} ({r['job_s_max']:.0f}) "
            f"| {r['planned_core_h']:.1f} | {r['thesis_frames']:,} | {r['thesis_jobs']:,} "
            f"| {r['thesis_core_h']:.1f} | {r['peak_mb']:.0f} |"
        )
    print(
        f"\nWall hours of the planned jobs on N one-core slots "
        f"({args.job_overhead_s:.0f} s overhead per job):\n"
    )
    print("| rule | " + " | ".join(f"{n:,} cores" for n in args.cores) + " |")
    print("|---|" + "---|" * len(args.cores))
    for rule, hours in wall.items():
        print(f"| {rule} | " + " | ".join(f"{hours[n]:.2f}" for n in args.cores) + " |")
    total = [sum(hours[n] for hours in wall.values()) for n in args.cores]
    print("| all, one after another | " + " | ".join(f"{h:.2f}" for h in total) + " |")


if __name__ == "__main__":
    main()
