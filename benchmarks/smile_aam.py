"""Time and memory of one ``aam_without_subject`` job on a workflow's own registered frames.

    python benchmarks/smile_aam.py WORK [--dataset psych] [--subject A] [--energy 0.95]

``WORK`` is a workflow run's ``work/<preset>`` folder (after ``register`` and the smile
table: ``model/<dataset>/smiles.csv``, ``register/mask.obj``, ``register/<dataset>/...``).
Runs what the rule runs (:func:`fourdface.stages.model.build_smile_aam`: the AAM of every
smile frame but the subject's, and the b-vectors of every smile frame) on one core, and
prints one Markdown row: CPU and wall seconds, peak resident memory, minor page faults,
training frames, and the shape / texture / combined modes. To compare two versions of
the code, run it from each checkout (``PYTHONPATH=<checkout>/src``) on the same ``WORK``.
"""

from __future__ import annotations

import argparse
import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import resource  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import fourdface  # noqa: E402
from fourdface.io.smiles import read_smile_table  # noqa: E402
from fourdface.stages.model import build_smile_aam  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("work", type=Path)
    parser.add_argument("--dataset", default="psych")
    parser.add_argument("--subject", default="A")
    parser.add_argument("--energy", type=float, default=0.95)
    args = parser.parse_args()
    smiles = read_smile_table(args.work / "model" / args.dataset / "smiles.csv")
    smiles = smiles[smiles["dataset"] == args.dataset]
    chunks = sorted(p for p in (args.work / "register" / args.dataset).glob("*/*") if p.is_dir())
    cpu, wall = time.process_time(), time.perf_counter()
    model, _, n_train = build_smile_aam(
        chunks,
        smiles,
        args.work / "register" / "mask.obj",
        train=lambda s: s["subject"] != args.subject,
        energy=args.energy,
    )
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    usage = resource.getrusage(resource.RUSAGE_SELF)
    print(
        "| code | CPU s | wall s | peak RSS GB | minor faults | training frames "
        "| shape / texture / combined modes |"
    )
    print("|---|---|---|---|---|---|---|")
    print(
        f"| {Path(fourdface.__file__).parents[2]} | {cpu:.0f} | {wall:.0f} "
        f"| {usage.ru_maxrss / 2**20:.2f} | {usage.ru_minflt} | {n_train} "
        f"| {len(model.shape.variances)} / {len(model.texture.variances)} / {model.n_params} |"
    )


if __name__ == "__main__":
    main()
