"""What the workflow's planning-time check of a data root costs at the thesis's size.

    python benchmarks/planning_check.py [--sequences 141] [--frames 1000]

Writes a data root of ``--sequences`` psych sequences of ``--frames`` frames each in a
temporary folder, every frame an OBJ (a real header and a few vertices), its MTL and a
BMP (3 files per frame, as 3dMD writes them), with labels, and times
:func:`fourdface.io.check.check_data_root` at planning (``deep=False``: the manifest,
labels, listings and the first OBJ's header of each sequence) three times, the
file-system cache warm after the first. Prints the CPU and wall seconds of each.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from fourdface.io.check import check_data_root
from fourdface.io.manifest import Manifest, Sequence, labels_stub, write_manifest

FRAME = "mtllib {stem}.mtl\nv 0 0 0\nv 100 0 0\nv 0 120 0\nusemtl skin\nf 1 2 3\n"


def write_root(root: Path, n_sequences: int, n_frames: int) -> Manifest:
    """The fake data root: per-frame OBJ, MTL and BMP, a manifest and valid labels."""
    sequences = []
    for i in range(n_sequences):
        subject = "ABCD"[i % 4]
        name = f"{subject}_{'D' if i % 2 else 'ND'}_closed_{i:03d}"
        folder = root / "psych" / name
        folder.mkdir(parents=True)
        for k in range(n_frames):
            stem = f"frame_{k:05d}"
            (folder / f"{stem}.obj").write_text(FRAME.format(stem=stem))
            (folder / f"{stem}.mtl").write_text(f"newmtl skin\nmap_Kd {stem}.bmp\n")
            (folder / f"{stem}.bmp").touch()
        sequences.append(Sequence("psych", name, subject, n_frames, f"psych/{name}"))
    manifest = Manifest(fps=60, subjects=list("ABCD"), sequences=sequences, name="planning")
    write_manifest(manifest, root)
    labels = labels_stub(manifest)
    labels["validated"] = "True"
    labels.to_csv(root / "psych" / "labels.csv", index=False)
    return manifest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequences", type=int, default=141)
    parser.add_argument("--frames", type=int, default=1000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        write_root(root, args.sequences, args.frames)
        n_files = 3 * args.sequences * args.frames
        print(f"{args.sequences} sequences x {args.frames} frames: {n_files:,} frame files")
        for attempt in range(3):
            cpu, wall = time.process_time(), time.perf_counter()
            problems = check_data_root(root)
            cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
            assert not problems, "\n".join(map(str, problems))
            print(f"  check {attempt + 1}: {cpu:.2f} CPU s, {wall:.2f} s wall")


if __name__ == "__main__":
    main()
