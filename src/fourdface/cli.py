"""The ``fourdface`` command: one subcommand per stage a user may run by hand.

The workflow (``snakemake``) runs the same library functions on whole data roots; the
subcommands are for one file, one sequence or a quick look.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import yaml

from fourdface import __version__
from fourdface.errors import FourDFaceError


def _add_preset(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--preset",
        default=None,
        help="configuration preset: tiny, default or thesis (default: the config's own)",
    )
    parser.add_argument(
        "--configfile",
        type=Path,
        default=None,
        help="configuration file (default: the repository's config/config.yaml)",
    )


def cmd_config(args: argparse.Namespace) -> int:
    """Print the resolved configuration of a preset (or one key of it)."""
    from fourdface.config import load_config

    config = load_config(args.configfile, args.preset)
    config.pop("presets")
    value: object = config
    if args.key:
        for part in args.key.split("."):
            if not isinstance(value, dict) or part not in value:
                raise FourDFaceError(f"no configuration key {args.key!r}")
            value = value[part]
    if isinstance(value, dict | list):
        print(yaml.safe_dump(value, sort_keys=False).rstrip())
    else:
        print(value)
    return 0


def cmd_manifest(args: argparse.Namespace) -> int:
    """Summarise the sequences of a data root (or the synthetic set a preset plans)."""
    from fourdface.io.manifest import frame_files, read_manifest

    if args.data_root is not None:
        manifest = read_manifest(args.data_root)
        if args.check:
            for seq in manifest.sequences:
                frame_files(args.data_root, seq)
    else:
        from fourdface.config import load_config
        from fourdface.synth import plan_manifest

        manifest = plan_manifest(load_config(args.configfile, args.preset))
    if args.json:
        print(json.dumps(manifest.to_dict(), indent=1))
        return 0
    print(f"{manifest.name or 'data root'}: {manifest.fps} fps, subjects {manifest.subjects}")
    for dataset in ("psych", "convo"):
        seqs = manifest.select(dataset)
        frames = sum(s.n_frames for s in seqs)
        print(f"  {dataset}: {len(seqs)} sequences, {frames} frames")
    print(f"  total: {len(manifest.sequences)} sequences, {manifest.n_frames} frames")
    return 0


def cmd_synth(args: argparse.Namespace) -> int:
    """Generate the synthetic 4D capture data set of a preset into a data root."""
    import logging

    from fourdface.config import load_config
    from fourdface.synth.generate import generate_dataset

    overrides = {"seed": args.seed} if args.seed is not None else None
    config = load_config(args.configfile, args.preset, overrides)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    manifest = generate_dataset(config, args.out, jobs=args.jobs)
    print(f"{args.out}: {len(manifest.sequences)} sequences, {manifest.n_frames} frames")
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    """Print the topology of an OBJ: vertices, duplicates, components, non-manifolds, holes."""
    from fourdface.io.obj import read_obj
    from fourdface.mesh import count_topology

    counts = count_topology(read_obj(args.mesh, load_texture=False)).to_dict()
    if args.json:
        print(json.dumps(counts, indent=1))
    else:
        width = max(map(len, counts))
        for key, value in counts.items():
            print(f"{key.replace('_', ' '):<{width}}  {value}")
    return 0


def cmd_clean(args: argparse.Namespace) -> int:
    """Clean a raw frame and write it with its Unified Texture Map (thesis 4.6)."""
    from fourdface.config import load_config
    from fourdface.preprocess import preprocess_frame

    config = load_config(args.configfile, args.preset)
    utm = dict(config["utm"], **({"size": args.utm_size} if args.utm_size else {}))
    qc = preprocess_frame(args.mesh, args.output, clean=config["clean"], utm=utm)
    if args.report:
        Path(args.report).write_text(json.dumps(qc, indent=1, default=str) + "\n")
    print(
        f"{args.output}: {qc['vertices']} vertices, {qc['faces']} faces, "
        f"{qc['components']} component(s), "
        + (f"UTM {qc['utm_px']} px, " if qc["utm_px"] else "no texture (flattened only), ")
        + f"{qc['total_s']:.2f} s"
    )
    return 0


def cmd_demosaic(args: argparse.Namespace) -> int:
    """Colour-reconstruct a raw Bayer camera image (thesis 3.2.1)."""
    from fourdface.io.bayer import demosaic_file

    demosaic_file(args.input, args.output, pattern=args.pattern, method=args.method)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``fourdface`` command."""
    parser = argparse.ArgumentParser(
        prog="fourdface",
        description=(
            "4D face captures to clean meshes, tracked and registered sequences, "
            "statistical models and synthetic stimuli. The whole pipeline runs with "
            "`snakemake --cores 2 results/exp1_classification.csv`; these subcommands "
            "run single stages by hand."
        ),
    )
    parser.add_argument("--version", action="version", version=f"fourdface {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("config", help="print the resolved configuration of a preset")
    _add_preset(p)
    p.add_argument("key", nargs="?", help="dotted key to print, e.g. track.rings")
    p.set_defaults(func=cmd_config)

    p = sub.add_parser(
        "manifest", help="list the sequences of a data root or of a preset's synthetic set"
    )
    _add_preset(p)
    p.add_argument("data_root", nargs="?", type=Path, help="data root with manifest.yaml")
    p.add_argument("--check", action="store_true", help="also check every frame folder")
    p.add_argument("--json", action="store_true", help="print the manifest as JSON")
    p.set_defaults(func=cmd_manifest)

    p = sub.add_parser("synth", help="generate the synthetic 4D capture data set of a preset")
    _add_preset(p)
    p.add_argument("--seed", type=int, default=None, help="seed (default: the config's)")
    p.add_argument("--out", type=Path, required=True, help="data root to write")
    p.add_argument("--jobs", type=int, default=1, help="sequences generated in parallel")
    p.set_defaults(func=cmd_synth)

    p = sub.add_parser("inspect", help="print the topology of an OBJ mesh")
    p.add_argument("mesh", type=Path, help="OBJ file (3dMD, Di4D or MeshLab style)")
    p.add_argument("--json", action="store_true", help="print the counts as JSON")
    p.set_defaults(func=cmd_inspect)

    p = sub.add_parser(
        "clean", help="clean a raw frame and write it with its unified texture map (thesis 4)"
    )
    _add_preset(p)
    p.add_argument("mesh", type=Path, help="raw OBJ with its MTL and texture atlas")
    p.add_argument("-o", "--output", type=Path, required=True, help="cleaned OBJ to write")
    p.add_argument("--utm-size", type=int, default=None, help="UTM side, pixels")
    p.add_argument("--report", type=Path, default=None, help="write the QC record as JSON")
    p.set_defaults(func=cmd_clean)

    p = sub.add_parser("demosaic", help="colour-reconstruct a raw Bayer image (thesis 3.2.1)")
    p.add_argument("input", type=Path, help="raw single-channel image (BMP, PNG, TIFF)")
    p.add_argument("output", type=Path, help="RGB image to write")
    p.add_argument("--pattern", default="RG", choices=["RG", "BG", "GR", "GB"])
    p.add_argument("--method", default="bilinear", choices=["bilinear", "vng", "ea"])
    p.set_defaults(func=cmd_demosaic)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit status (2 on a bad input or configuration)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0
    try:
        return func(args)
    except FourDFaceError as exc:
        print(f"fourdface {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
