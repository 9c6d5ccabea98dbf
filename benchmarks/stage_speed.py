"""Per-frame time of the workflow's per-frame stages, this tree against another commit.

Synthesis, cleaning (with the Unified Texture Map), tracking and registration are most of
the main job's time. This measures them per frame on one sequence of a preset (registered
as the workflow's first chunk of it, to a mask cut from its own annotated frame, which is
not timed), for the working tree
and for ``--against REV`` (its ``src/``, configuration and schema, extracted with ``git
archive``): one tree after the other, ``--repeats`` times in alternation, each run in its
own process pinned to one core with BLAS/OpenMP/llvmpipe at one thread. Per stage it
prints the CPU seconds per frame (``time.process_time``) of the fastest repeat, the ratio
this tree / REV, and whether the two trees' outputs (raw frames, cleaned frames and UTMs,
tracks, the mask and the registered frames) are equal byte for byte. Run from the repository root::

    python benchmarks/stage_speed.py --against 68f6e5d [--sequence psych/A_D_closed_01]
"""

from __future__ import annotations

import argparse
import datetime
import filecmp
import inspect
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
#: Each stage's output, under a run's folder.
OUTPUTS = {
    "synthesis": "raw",
    "cleaning": "clean",
    "tracking": "track.csv",
    "registration": "register",
}
THREADS = {
    var: "1"
    for var in (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "NUMEXPR_NUM_THREADS",
        "LP_NUM_THREADS",  # Mesa llvmpipe (the UTM rendering, the synthetic cameras)
    )
}


def worker(out: Path, preset: str, dataset: str, sequence: str) -> None:
    """Generate, clean, track and register one sequence with the ``fourdface`` on ``sys.path``;
    print the CPU and wall seconds of each stage as JSON."""
    from fourdface.config import load_config
    from fourdface.synth.generate import planned_sequence

    try:  # the generator writes through the stage layer (issue #37)
        from fourdface.stages.synth import synth_sequence
    except ImportError:  # f5b95b2 and earlier
        from fourdface.synth.generate import generate_sequence as synth_sequence

    config = load_config(preset=preset)
    try:  # the generator's typed section (issue #37)
        from fourdface.config import synth_config

        synth = synth_config(config)
    except ImportError:  # the whole configuration before it
        synth = config
    try:  # the stage layer (fourdface.stages) and typed configuration
        from fourdface.config import Settings
        from fourdface.stages.clean import preprocess_chunk, sequence_qc
        from fourdface.stages.track import track_cleaned_sequence

        settings = Settings.from_mapping(config)
        clean_params, utm_params, track_params = settings.clean, settings.utm, settings.track
    except ImportError:  # a commit before them (f5b95b2 and earlier)
        from fourdface.preprocess import preprocess_chunk, sequence_qc
        from fourdface.track.sequence import track_cleaned_sequence

        clean_params, utm_params, track_params = config["clean"], config["utm"], config["track"]

    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
    seq = planned_sequence(synth, dataset, sequence)
    raw, annotation, clean = out / "raw", out / "annotation.csv", out / "clean"
    times: dict[str, tuple[float, float]] = {}

    def timed(stage: str, run: Callable[[], object]) -> None:
        cpu, wall = time.process_time(), time.perf_counter()
        run()
        times[stage] = (time.process_time() - cpu, time.perf_counter() - wall)

    timed(
        "synthesis",
        lambda: synth_sequence(synth, dataset, sequence, raw, annotation, out / "truth"),
    )
    frames = sorted(raw.glob("frame_*.obj"))
    timed(
        "cleaning",
        lambda: preprocess_chunk(frames, 0, clean / "0000", clean=clean_params, utm=utm_params),
    )
    sequence_qc([clean / "0000"]).to_csv(clean / "qc.csv", index=False)
    timed(
        "tracking",
        lambda: track_cleaned_sequence(
            clean, annotation, out / "track.csv", track_params, frame=seq.annotated_frame
        ),
    )
    timed("registration", _registration(config, seq, out))
    print(json.dumps({"frames": len(frames), "times": times}))


def _registration(config: dict, seq: Any, out: Path) -> Callable[[], object]:
    """The workflow's ``register_chunk`` of chunk 0 of ``seq`` (the manifest's
    ``Sequence``) into ``out/register/0000``, as a call to time; the mask it reads
    (``out/register/mask``, rule ``registration_mask``) is cut from the sequence's own
    annotated frame first."""
    from fourdface.register.dense import DenseParams

    try:  # the stage layer, the mask's files in fourdface.io (issue #37)
        from fourdface.io.mask import read_mask
        from fourdface.stages.register import make_registration_mask, register_chunk
    except ImportError:
        try:  # the stage layer before issue #37
            from fourdface.stages.register import (
                make_registration_mask,
                read_mask,
                register_chunk,
            )
        except ImportError:  # f5b95b2 and earlier
            from fourdface.register import read_mask, register_chunk
            from fourdface.register.mask import make_registration_mask

    cfg, qc, annotation = config["register"], out / "clean" / "qc.csv", out / "annotation.csv"
    mask, landmarks = (
        out / "register" / "mask" / "mask.obj",
        out / "register" / "mask" / "mask_landmarks.csv",
    )
    make_registration_mask(
        qc,
        annotation,
        mask,
        landmarks,
        mask=cfg["mask"],
        margin_iod=cfg["mask_margin_iod"],
        texture_size=cfg["texture_size"],
    )
    chunk, dense = out / "register" / "0000", DenseParams.from_mapping(config["dense"])
    if "mask_obj" in inspect.signature(register_chunk).parameters:  # as the rule's script
        from fourdface.config import RegisterSettings

        settings = RegisterSettings.from_mapping(cfg)
        return lambda: register_chunk(
            mask,
            landmarks,
            qc,
            annotation,
            seq,
            "0000",
            config["chunk_frames"],
            chunk,
            register=settings,
            dense=dense,
        )
    return lambda: register_chunk(  # f5b95b2's rule script
        read_mask(mask, landmarks),
        qc,
        annotation,
        range(min(config["chunk_frames"], seq.n_frames)),
        chunk,
        texture_size=cfg["texture_size"],
        method=cfg["method"],
        annotated_frame=seq.annotated_frame,
        dense=dense,
    )


def _sources(rev: str, into: Path) -> Path:
    """``src/`` of commit ``rev`` with its configuration and schema, extracted under
    ``into`` (the package reads both from the checkout it lies in)."""
    into.mkdir(parents=True)
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "src", "config", "workflow/schemas"],
        capture_output=True,
    )
    if archive.returncode:
        raise SystemExit(f"--against {rev}: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into / "src"


def _run(src: Path, out: Path, args: argparse.Namespace) -> dict:
    dataset, sequence = args.sequence.split("/")
    env = {**os.environ, **THREADS, "PYTHONPATH": str(src)}
    command = [sys.executable, __file__, "--worker", str(out), args.preset, dataset, sequence]
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"the run with {src} failed:\n{done.stderr[-3000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def _differing(a: Path, b: Path) -> list[str]:
    """Outputs (under ``raw``, ``clean``, ``track.csv``) that differ between the runs in
    ``a`` and ``b`` or exist in one only; the QC tables hold timings and are skipped."""
    names = {
        p.relative_to(root)
        for root in (a, b)
        for p in root.rglob("*")
        if p.is_file() and p.relative_to(root).parts[0] in OUTPUTS.values()
    }
    return sorted(
        str(name)
        for name in names
        if name.name != "qc.csv"
        and not (
            (a / name).is_file()
            and (b / name).is_file()
            and filecmp.cmp(a / name, b / name, shallow=False)
        )
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--against", required=True, help="the commit to compare with")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--sequence", default="psych/A_D_closed_01", help="DATASET/SEQUENCE")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="stage_speed_") as tmp:
        tmp = Path(tmp)
        trees = {"this tree": ROOT / "src", args.against: _sources(args.against, tmp / "against")}
        best: dict[str, dict[str, tuple[float, float]]] = {name: {} for name in trees}
        frames = 0
        for repeat in range(args.repeats):
            for name, src in trees.items():
                out = tmp / "out" / name.replace(" ", "_") / str(repeat)
                result = _run(src, out, args)
                frames = result["frames"]
                for stage, (cpu, wall) in result["times"].items():
                    if stage not in best[name] or cpu < best[name][stage][0]:
                        best[name][stage] = (cpu, wall)
                print(f"repeat {repeat + 1}, {name}: {result['times']}", file=sys.stderr)
        ours, theirs = (tmp / "out" / name.replace(" ", "_") / "0" for name in trees)
        differing = _differing(ours, theirs)
        print(
            f"{datetime.date.today()}, {platform.node()}, {os.cpu_count()} CPUs, "
            f"load {os.getloadavg()[0]:.1f}; `{args.preset}` {args.sequence}, {frames} frames, "
            f"best of {args.repeats}"
        )
        print(f"\n| stage | this tree, CPU s/frame | {args.against} | ratio | outputs |")
        print("|---|---|---|---|---|")
        for stage, output in OUTPUTS.items():
            a, b = best["this tree"][stage][0] / frames, best[args.against][stage][0] / frames
            same = not any(Path(d).parts[0] == output for d in differing)
            print(
                f"| {stage} | {a:.3f} | {b:.3f} | {a / b:.2f} | {'equal' if same else 'differ'} |"
            )
        if differing:
            print(f"\n{len(differing)} files differ, e.g. {', '.join(differing[:5])}")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--worker":
        worker(Path(sys.argv[2]), *sys.argv[3:6])
    else:
        main()
