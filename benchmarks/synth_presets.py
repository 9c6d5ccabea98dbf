"""Time and size of the synthetic data set per preset (issue #3).

Generates the first ``--frames`` frames of one psych and one convo sequence of each preset
on one core, and projects the whole data set's generation time (one core, and 2 cores as
the workflow runs it) and disk size from the per-frame figures. Run from the repository
root::

    python benchmarks/synth_presets.py --frames 10
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fourdface.config import load_config, synth_config
from fourdface.stages.synth import synth_frame
from fourdface.synth import generate
from fourdface.synth.identity import identity_for
from fourdface.synth.plan import plan_manifest


def measure(preset: str, frames: int) -> dict[str, float]:
    """Seconds and bytes per frame (raw frame + ground truth) of a preset, projected."""
    config = load_config(preset=preset)
    manifest = plan_manifest(synth_config(config))
    seconds = size = count = 0.0
    for dataset in ("psych", "convo"):
        seq = manifest.select(dataset)[0]
        identity = identity_for(seq.subject, config["seed"])
        track = generate.expression_track(
            synth_config(config), generate.sequence_scenario(synth_config(config), seq)
        )
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp)
            start = time.process_time()
            for k in range(min(frames, seq.n_frames)):
                synth_frame(synth_config(config), seq, identity, track.at(k), k, root, root)
                count += 1
            seconds += time.process_time() - start
            size += sum(p.stat().st_size for p in root.iterdir())
    per_frame_s, per_frame_b = seconds / count, size / count
    n = manifest.n_frames
    return {
        "frames": n,
        "s_per_frame": per_frame_s,
        "MB_per_frame": per_frame_b / 1e6,
        "hours_1_core": per_frame_s * n / 3600,
        "minutes_2_cores": per_frame_s * n / 120,
        "GB_total": per_frame_b * n / 1e9,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10, help="frames timed per sequence")
    parser.add_argument("--presets", nargs="+", default=["tiny", "default", "thesis"])
    args = parser.parse_args()
    print("| preset | frames | s/frame (1 core) | MB/frame | 1 core | 2 cores | disk |")
    print("|---|---|---|---|---|---|---|")
    for preset in args.presets:
        m = measure(preset, args.frames)
        print(
            f"| {preset} | {m['frames']:,} | {m['s_per_frame']:.3f} | {m['MB_per_frame']:.2f} "
            f"| {m['hours_1_core']:.2f} h | {m['minutes_2_cores']:.1f} min | "
            f"{m['GB_total']:.1f} GB |"
        )


if __name__ == "__main__":
    main()
