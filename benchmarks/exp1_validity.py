"""Experiment 1's stability over generator seeds and its validity control (issue #8).

    python benchmarks/exp1_validity.py --out DIR [--seeds 0 1 2] [--control-seed 0]
        [--preset default] [--cores 2] [--landmarks track] [--set KEY=VALUE ...]

Each condition is a clean clone of this repository's HEAD under ``DIR/<condition>`` whose
``config/config.yaml`` has its ``seed`` (and, for the control, ``au6_difference: false``:
both smile types get the same AU6, so nothing tells them apart) set. In each clone the
workflow runs the psych half of experiment 1's inputs (synthetic data, cleaning,
tracking, registration, the four AAMs without a subject and their b-vectors); experiment
1 is then run on the psych smiles with the preset's grid and selection, and its
per-subject table is written to ``DIR/<condition>/psych_exp1.csv``. Prints one Markdown
row per condition: mean AUC and accuracy over the test subjects, the per-subject AUCs,
and the condition's wall time.

With ``--landmarks truth`` the frames are registered with the generator's true landmarks
(``register.landmarks: truth``): no tracking, about a third less time, and a test of the
classifier rather than of the tracker. ``--set KEY=VALUE`` sets the first ``KEY:`` line of
each clone's configuration as well (``--set annotator_noise_pct_iod=0 --set anchor=0``:
exact annotations, the thesis's tracker).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import time
from pathlib import Path

from fourdface.config import load_config
from fourdface.experiments.exp1 import experiment1
from fourdface.experiments.params import Exp1Params
from fourdface.experiments.smiles import read_smile_table
from fourdface.model.bvectors import read_bvectors

REPO = Path(__file__).resolve().parents[1]


def _set(config: Path, key: str, value: str) -> None:
    """Set the first ``key:`` line of the YAML file (indentation kept) to ``value``."""
    text = config.read_text()
    pattern = re.compile(rf"^(\s*){re.escape(key)}:.*$", re.MULTILINE)
    if not pattern.search(text):
        raise SystemExit(f"{config}: no {key!r} key")
    config.write_text(pattern.sub(lambda m: f"{m.group(1)}{key}: {value}", text, count=1))


def run_condition(
    out: Path,
    name: str,
    seed: int,
    au6: bool,
    preset: str,
    cores: int,
    landmarks: str,
    settings: list[tuple[str, str]],
) -> dict:
    """Clone, configure, run the workflow's psych experiment-1 inputs, classify."""
    clone = out / name
    if not clone.exists():
        subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
    config = clone / "config" / "config.yaml"
    _set(config, "seed", str(seed))
    _set(config, "au6_difference", "true" if au6 else "false")
    _set(config, "landmarks", landmarks)
    _set(config, "preset", preset)
    for key, value in settings:
        _set(config, key, value)
    cfg = load_config(config)
    subjects = sorted(cfg["synth"]["psych_validated"])
    model = Path("work") / preset / "model" / "psych"
    targets = [str(model / "smiles.csv")]
    targets += [str(model / f"bvectors_without_{s}.csv") for s in subjects]
    env = {**os.environ, "PYTHONPATH": str(clone / "src")}
    start = time.perf_counter()
    with open(clone / "validity_snakemake.log", "w") as log:
        subprocess.run(
            ["snakemake", "--cores", str(cores), *targets],
            cwd=clone,
            env=env,
            check=True,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    files = {s: read_bvectors(clone / model / f"bvectors_without_{s}.csv") for s in subjects}
    smiles = {"psych": read_smile_table(clone / model / "smiles.csv")}
    table, _ = experiment1(
        smiles,
        {"psych": files},
        Exp1Params.from_mapping(cfg["exp1"]),
        selection=cfg["exp1"]["selection"],
        n_jobs=cores,
    )
    wall = time.perf_counter() - start
    table.to_csv(clone / "psych_exp1.csv", index=False)
    per_subject = table[table["subject"].isin(subjects)]
    return {
        "condition": name,
        "seed": seed,
        "au6_difference": au6,
        "mean_auc": float(per_subject["auc"].mean()),
        "mean_accuracy": float(per_subject["accuracy"].mean()),
        "aucs": " / ".join(f"{a:.2f}" for a in per_subject["auc"]),
        "wall_min": wall / 60,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    parser.add_argument("--control-seed", type=int, default=0)
    parser.add_argument("--no-control", action="store_true")
    parser.add_argument("--preset", default="default")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--landmarks", choices=("track", "truth"), default="track")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args()
    settings = [tuple(kv.split("=", 1)) for kv in args.set]
    if any(len(kv) != 2 for kv in settings):
        parser.error("--set takes KEY=VALUE")
    args.out.mkdir(parents=True, exist_ok=True)
    conditions = (
        [] if args.no_control else [(f"control_seed{args.control_seed}", args.control_seed, False)]
    )
    conditions += [(f"seed{s}", s, True) for s in args.seeds]
    print(
        f"# {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, preset {args.preset}, "
        f"{args.cores} cores, landmarks {args.landmarks}, load {os.getloadavg()[0]:.1f}"
        + "".join(f", {k}: {v}" for k, v in settings)
    )
    print(
        "| condition | seed | AU6 difference | mean AUC | mean accuracy | AUC A / B / C / D "
        "| wall min |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, seed, au6 in conditions:
        r = run_condition(
            args.out, name, seed, au6, args.preset, args.cores, args.landmarks, settings
        )
        print(
            f"| {r['condition']} | {r['seed']} | {r['au6_difference']} | {r['mean_auc']:.3f} "
            f"| {r['mean_accuracy']:.3f} | {r['aucs']} | {r['wall_min']:.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
