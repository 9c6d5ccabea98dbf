"""The ``fourdface`` command: one subcommand per stage a user may run by hand.

The workflow (``snakemake``) runs the same library functions on whole data roots; the
subcommands are for one file, one sequence or a quick look.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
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


def cmd_runs(args: argparse.Namespace) -> int:
    """List the runs of a working directory: the default run's folders, then each
    ``runs/<name>/`` with what its configuration changed (its ``run.yaml``)."""
    from fourdface.config import default_values, load_config, run_paths
    from fourdface.runs import read_run_record

    default = run_paths(load_config(args.configfile), default_values(args.configfile))
    present = "" if (args.directory / default.results).is_dir() else " (not run yet)"
    print(f"default: {default.results}/, {default.work}/{present}")
    for record in sorted((args.directory / "runs").glob("*/run.yaml")):
        data = read_run_record(record)
        config = data.get("config") or {}
        named = {k: config[k] for k in ("data_root", "preset", "seed") if config.get(k) is not None}
        changed = {**named, **(data.get("changed") or {})}
        what = ", ".join(f"{k}={v}" for k, v in changed.items())
        print(f"{record.parent.relative_to(args.directory)}/: {what}")
    return 0


def cmd_manifest(args: argparse.Namespace) -> int:
    """Summarise the sequences of a data root (or the synthetic set a preset plans);
    with ``--check``, list every problem of the data root and end in a verdict (exit
    status 1 on problems)."""
    from fourdface.io.manifest import read_manifest

    if args.init:
        return _init_manifest(args)
    if args.check:
        from fourdface.io.check import check_data_root, format_report

        if args.data_root is None:
            raise FourDFaceError("manifest --check needs the DATA_ROOT to check")
        problems = check_data_root(args.data_root, deep=True)
        manifest = None if problems else read_manifest(args.data_root)
        print(format_report(problems, args.data_root, manifest))
        return 1 if problems else 0
    if args.data_root is not None:
        manifest = read_manifest(args.data_root)
    else:
        from fourdface.config import load_config, synth_config
        from fourdface.synth import plan_manifest

        manifest = plan_manifest(synth_config(load_config(args.configfile, args.preset)))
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


def _init_manifest(args: argparse.Namespace) -> int:
    """``fourdface manifest --init``: write manifest.yaml and psych/labels.csv stubs."""
    from fourdface.io.manifest import frame_files, head_extent, init_manifest, write_manifest_stubs

    if args.data_root is None:
        raise FourDFaceError("manifest --init needs the DATA_ROOT to scan")
    try:
        manifest = init_manifest(
            args.data_root,
            fps=args.fps,
            name=args.name,
            subject_pattern=args.subject_pattern,
            conversation_pattern=args.conversation_pattern,
            units=args.units,
        )
        written = write_manifest_stubs(manifest, args.data_root, force=args.force)
    except FourDFaceError:
        raise
    except (ValueError, FileExistsError) as exc:
        raise FourDFaceError(str(exc)) from None
    for path in filter(None, written):
        print(f"wrote {path}")
    for dataset in ("psych", "convo"):
        seqs = manifest.select(dataset)
        frames = sum(s.n_frames for s in seqs)
        print(f"  {dataset}: {len(seqs)} sequences, {frames} frames")
    units = f"units: {manifest.units}"
    if args.units is None:
        extent = head_extent(frame_files(args.data_root, manifest.sequences[0])[0])
        units += f" (guessed from a head {extent:.3g} units across; check it)"
    print(f"  {units}")
    print(
        f"  subjects {', '.join(manifest.subjects)}; fps {manifest.fps} (check it); "
        "fill in psych/labels.csv (smile_type, duchenne, open_mouth, validated), then "
        f"run `fourdface manifest {args.data_root} --check`"
    )
    return 0


def cmd_synth(args: argparse.Namespace) -> int:
    """Generate the synthetic 4D capture data set of a preset into a data root."""
    import logging

    from fourdface.config import load_config, synth_config
    from fourdface.stages.synth import generate_dataset

    overrides = {"seed": args.seed} if args.seed is not None else None
    config = load_config(args.configfile, args.preset, overrides)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    manifest = generate_dataset(synth_config(config), args.out, jobs=args.jobs)
    print(f"{args.out}: {len(manifest.sequences)} sequences, {manifest.n_frames} frames")
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    """Print the topology of an OBJ: vertices, duplicates, components, non-manifolds, holes.

    Only the geometry is read: a missing or broken MTL or texture does not matter here.
    """
    from fourdface.io.obj import read_obj
    from fourdface.mesh import count_topology

    counts = count_topology(read_obj(args.mesh, load_texture=False, materials=False)).to_dict()
    if args.json:
        print(json.dumps(counts, indent=1))
    else:
        width = max(map(len, counts))
        for key, value in counts.items():
            print(f"{key.replace('_', ' '):<{width}}  {value}")
    return 0


def cmd_clean(args: argparse.Namespace) -> int:
    """Clean a raw frame, or a folder of a sequence's raw frames, with its Unified Texture
    Map (thesis 4.6; a folder: with the failed-frame replacements of 4.7)."""
    from dataclasses import replace

    from fourdface.config import load_settings
    from fourdface.io.manifest import MM_PER_UNIT
    from fourdface.stages.clean import clean_folder, preprocess_frame

    settings = load_settings(args.configfile, args.preset)
    utm = replace(settings.utm, size=args.utm_size) if args.utm_size else settings.utm
    if args.mesh.is_dir():
        if args.no_utm or args.report:
            raise FourDFaceError(
                f"{args.mesh}: --no-utm and --report are for one OBJ; a folder is cleaned "
                "with UTMs and its QC goes to OUTPUT/qc.csv"
            )
        with _warnings_to_stderr(args.command, progress=True):
            qc = clean_folder(
                args.mesh,
                args.output,
                chunk_frames=settings.chunk_frames,
                clean=settings.clean,
                utm=utm,
                mm_per_unit=MM_PER_UNIT[args.units],
            )
        print(
            f"{args.output}: {len(qc)} frames cleaned, {int(qc['replaced'].sum())} failed and "
            f"replaced (qc.csv), in {qc['chunk'].nunique()} chunk folder(s)"
        )
        return 0
    with _warnings_to_stderr(args.command):
        qc = preprocess_frame(
            args.mesh,
            args.output,
            clean=settings.clean,
            utm=utm,
            flatten=not args.no_utm,
            require_utm=args.utm_size is not None,
            mm_per_unit=MM_PER_UNIT[args.units],
        )
    if args.report:
        Path(args.report).write_text(json.dumps(qc, indent=1, default=str) + "\n")
    if args.no_utm:
        texture = "not flattened (--no-utm), "
    elif qc["utm_px"]:
        texture = f"UTM {qc['utm_px']} px, "
    else:
        texture = "no texture (flattened only), "
    print(
        f"{args.output}: {qc['vertices']} vertices, {qc['faces']} faces, "
        f"{qc['components']} component(s), {texture}{qc['total_s']:.2f} s"
    )
    return 0


@contextmanager
def _warnings_to_stderr(command: str, *, progress: bool = False) -> Iterator[None]:
    """Print the library's logged warnings as ``fourdface COMMAND: warning: ...`` lines;
    with ``progress`` its progress messages too, as ``fourdface COMMAND: ...``."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setLevel(logging.INFO if progress else logging.WARNING)
    handler.setFormatter(_CommandFormatter(command))
    logger = logging.getLogger("fourdface")
    level = logger.level
    if progress and not logger.isEnabledFor(logging.INFO):
        logger.setLevel(logging.INFO)
    logger.addHandler(handler)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)


class _CommandFormatter(logging.Formatter):
    """``fourdface COMMAND: message``, with ``warning:`` before a warning's message."""

    def __init__(self, command: str) -> None:
        super().__init__()
        self.command = command

    def format(self, record: logging.LogRecord) -> str:
        kind = "warning: " if record.levelno >= logging.WARNING else ""
        return f"fourdface {self.command}: {kind}{record.getMessage()}"


def cmd_track(args: argparse.Namespace) -> int:
    """Track the 28 landmarks through a sequence's cleaned frames (thesis 5.5), from its
    annotated frame or, without ``--init``, from landmarks placed automatically."""
    import logging
    from dataclasses import replace

    from fourdface.config import load_settings
    from fourdface.stages.track import track_folder

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    settings = load_settings(args.configfile, args.preset)
    track, search = settings.track, settings.track.search
    if args.measure:
        search = replace(search, measure=args.measure)
    if args.features:
        search = replace(search, features=tuple(args.features.split(",")))
    track = replace(track, method=args.method or track.method, search=search)
    tracks, annotation = track_folder(
        args.clean_dir,
        args.output,
        track,
        annotation=args.init,
        frame=args.frame,
        dense=settings.dense,
    )
    if args.init is None:
        print(f"{annotation}: frame {tracks.annotated_frame}'s landmarks, placed automatically")
    print(
        f"{args.output}: 28 landmarks x {tracks.n_frames} frames from frame "
        f"{tracks.annotated_frame}, {tracks.n_frames / max(tracks.seconds, 1e-9):.1f} frames/s"
    )
    return 0


def cmd_register(args: argparse.Namespace) -> int:
    """Register a sequence's cleaned frames to the registration mask (thesis 5.6)."""
    from fourdface import layout
    from fourdface.config import load_settings
    from fourdface.errors import CaptureFormatError
    from fourdface.io.landmarks import read_annotation
    from fourdface.io.mask import mask_landmarks_path, read_mask
    from fourdface.stages.register import make_registration_mask, register_folder, register_frames

    settings = load_settings(args.configfile, args.preset)
    size = args.texture_size or settings.register.texture_size
    method = args.method or settings.register.method
    mask_landmarks = mask_landmarks_path(args.mask)
    if not args.mask.is_file():
        if args.annotation is None:
            raise FourDFaceError(
                f"{args.mask}: no such mask; give --annotation (and --reference, default "
                "CLEAN_DIR) to make it"
            )
        make_registration_mask(
            layout.qc_file(args.reference or args.clean_dir),
            args.annotation,
            args.mask,
            mask_landmarks,
            margin_iod=settings.register.mask_margin_iod,
            texture_size=size,
        )
    mask = read_mask(args.mask, mask_landmarks)
    qc_path = layout.qc_file(args.clean_dir)
    annotated = args.annotated_frame
    if method == "dense" and annotated is None:
        try:
            annotated, _ = read_annotation(args.landmarks)
        except CaptureFormatError as exc:
            raise FourDFaceError(
                f"{exc}; --method dense starts from the annotated frame: give "
                "--annotated-frame N, or the annotation as --landmarks"
            ) from exc
    with _warnings_to_stderr(args.command, progress=True):
        if args.frames:  # one chunk folder, as one register_chunk job writes
            start, _, stop = args.frames.partition(":")
            frames = range(int(start), int(stop) if stop else int(start) + 1)
            qc = register_frames(
                mask,
                qc_path,
                args.landmarks,
                frames,
                args.output,
                texture_size=size,
                method=method,
                annotated_frame=annotated,
                dense=settings.dense,
                spline=settings.register.spline,
            )
        else:  # every frame, in the sequence's chunk folders as the workflow writes them
            qc = register_folder(
                mask,
                qc_path,
                args.landmarks,
                args.output,
                chunk_frames=settings.chunk_frames,
                texture_size=size,
                method=method,
                annotated_frame=annotated,
                dense=settings.dense,
                spline=settings.register.spline,
            )
    print(
        f"{args.output}: {int(qc['ok'].sum())} of {len(qc)} frames registered to a mask of "
        f"{len(mask.vertices)} vertices, {qc['seconds'].mean():.3f} s per frame"
    )
    return 0


def cmd_aam(args: argparse.Namespace) -> int:
    """Build a 3D AAM of registered frames and write their b-vectors (thesis 6.3)."""
    from fourdface.config import load_settings
    from fourdface.io.aam import write_aam
    from fourdface.io.bvectors import write_bvectors
    from fourdface.stages.model import build_registered_aam

    energy = args.energy or load_settings(args.configfile, args.preset).aam.energy
    model, table = build_registered_aam(args.chunk_dirs, args.mask, energy=energy)
    write_aam(args.output, model)
    if args.bvectors:
        write_bvectors(args.bvectors, table)
    print(
        f"{args.output}: AAM of {sum(len(f) for f, _ in table.values())} frames, "
        f"{len(model.shape.variances)} shape / {len(model.texture.variances)} texture / "
        f"{model.n_params} combined modes ({energy:.0%} of the energy each)"
    )
    return 0


def cmd_demosaic(args: argparse.Namespace) -> int:
    """Colour-reconstruct a raw Bayer camera image (thesis 3.2.1)."""
    from fourdface.io.bayer import demosaic_file

    demosaic_file(args.input, args.output, pattern=args.pattern, method=args.method)
    return 0


def cmd_annotate(args: argparse.Namespace) -> int:
    """Serve the browser landmarking tool for a data root on 127.0.0.1 (thesis 5.5.3)."""
    import logging

    from fourdface.landmarks.server import serve
    from fourdface.landmarks.session import AnnotationSession

    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    session = AnnotationSession(
        args.data_root,
        clean_dir=args.clean_dir,
        reference=args.reference,
        reference_landmarks=args.reference_landmarks,
    )
    serve(session, args.port)
    return 0


def cmd_ratings(args: argparse.Namespace) -> int:
    """Analyse the perceptual studies' data files (thesis 7.5, 7.8: Tables 7.7-7.14,
    7.17-7.18, Figures 7.3-7.7, 7.9)."""
    from fourdface.stages.study import write_ratings_analysis

    tables, counts = write_ratings_analysis(args.ratings, args.output, min_seconds=args.min_seconds)
    print(
        f"{counts['participants']} participants ({counts['incomplete_participants']} "
        f"incomplete, discarded); {counts['trials']} trials of the others, "
        f"{counts['short_trials']} shorter than the shortest video and "
        f"{counts['missing_ratings']} missing ratings discarded"
    )
    for name, table in tables.items():
        print(f"\n{name}\n{table.to_string(index=False)}")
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
        "runs",
        help="list the runs of a working directory and what each changed (fourdface.runs)",
    )
    p.add_argument(
        "--configfile",
        type=Path,
        default=None,
        help="configuration file runs are named against (default: config/config.yaml)",
    )
    p.add_argument("directory", nargs="?", type=Path, default=Path("."), help="working directory")
    p.set_defaults(func=cmd_runs)

    p = sub.add_parser(
        "manifest", help="list the sequences of a data root or of a preset's synthetic set"
    )
    _add_preset(p)
    p.add_argument("data_root", nargs="?", type=Path, help="data root with manifest.yaml")
    p.add_argument(
        "--check",
        action="store_true",
        help="check everything the workflow reads from DATA_ROOT (frames, textures, labels, "
        "ELAN files, annotations, units, orientation); list every problem; exit 1 on any",
    )
    p.add_argument("--json", action="store_true", help="print the manifest as JSON")
    p.add_argument(
        "--init",
        action="store_true",
        help="scan DATA_ROOT's folders of OBJ frames and write manifest.yaml and "
        "psych/labels.csv stubs (rule: docs/manifest.md)",
    )
    p.add_argument(
        "--fps", type=int, default=60, help="with --init: capture rate (default 60, 3dMD's)"
    )
    p.add_argument("--name", default=None, help="with --init: manifest name (default: folder)")
    p.add_argument(
        "--units",
        choices=("mm", "cm", "m"),
        default=None,
        help="with --init: the frames' units (default: guessed from the first frame's size)",
    )
    p.add_argument(
        "--subject-pattern",
        default=None,
        help="with --init: regex with group (?P<subject>...) matched against each psych "
        "folder name (default: the name up to the first '_')",
    )
    p.add_argument(
        "--conversation-pattern",
        default=None,
        help="with --init: regex matched against each convo/<conv> folder name, with "
        "groups (?P<c1>..)(?P<c2>..) or (?P<first>..)(?P<second>..)(?P<session>..) "
        "(default: the two subjects' names, '_', the session; sides swap every session)",
    )
    p.add_argument("--force", action="store_true", help="with --init: overwrite existing stubs")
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
        "clean",
        help="clean a raw frame, or a folder of a sequence's raw frames, with unified "
        "texture maps (thesis 4)",
        description="Clean one raw OBJ into OUTPUT (an OBJ), or every *.obj of a folder "
        "(natural order: frame_2 before frame_10) into OUTPUT as the workflow's clean "
        "folder of one sequence: chunk folders 0000/, 0001/, ... of chunk_frames frames "
        "(frame_NNNNN.obj/.mtl/.png and the chunk's qc.csv) and the sequence's qc.csv, a "
        "failed frame replaced by its nearest cleaned neighbour (thesis 4.7). "
        "`fourdface track` and `register` take that folder.",
    )
    _add_preset(p)
    p.add_argument(
        "mesh",
        type=Path,
        help="raw OBJ with its MTL and texture atlas, or a folder of one sequence's raw OBJs",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        help="cleaned OBJ to write, or (for a folder) the sequence's clean folder",
    )
    p.add_argument(
        "--units",
        choices=("mm", "cm", "m"),
        default="mm",
        help="length unit of the raw vertices (default mm); cleaned frames are in mm",
    )
    utm = p.add_mutually_exclusive_group()
    utm.add_argument(
        "--utm-size",
        type=int,
        default=None,
        help="UTM side, pixels (default: the config's); one OBJ without texture is then refused",
    )
    utm.add_argument(
        "--no-utm",
        action="store_true",
        help="one OBJ: clean without flattening (e.g. a closed surface), keep the raw "
        "texture and its uv",
    )
    p.add_argument("--report", type=Path, default=None, help="one OBJ: write its QC record as JSON")
    p.set_defaults(func=cmd_clean)

    p = sub.add_parser(
        "track", help="track the 28 landmarks through a sequence's cleaned frames (thesis 5.5)"
    )
    _add_preset(p)
    p.add_argument(
        "clean_dir",
        type=Path,
        help="the sequence's cleaned frames: the folder `fourdface clean FOLDER` or the "
        "workflow wrote (chunk folders + qc.csv), or a folder of frame_NNNNN.obj",
    )
    p.add_argument(
        "--init",
        "--annotation",
        type=Path,
        default=None,
        help="annotated landmarks (28, named); without it the landmarks of --frame are "
        "placed automatically (template face) and written as OUTPUT's <stem>_annotation.csv",
    )
    p.add_argument(
        "--frame",
        type=int,
        default=None,
        help="annotated frame, if --init has none; without --init the frame to annotate "
        "(default 0)",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="tracks table to write")
    p.add_argument(
        "--method",
        choices=["descriptor", "dense"],
        default=None,
        help="the thesis's descriptor tracker or the dense map (default: track.method)",
    )
    p.add_argument("--measure", choices=["ssd", "lincomb", "pca"], default=None)
    p.add_argument("--features", default=None, help="texture, curvature or texture,curvature")
    p.set_defaults(func=cmd_track)

    p = sub.add_parser(
        "register", help="register a sequence's cleaned frames to the mask (thesis 5.6)"
    )
    _add_preset(p)
    p.add_argument(
        "clean_dir",
        type=Path,
        help="the sequence's clean folder (chunk folders + qc.csv), as `fourdface clean "
        "FOLDER` or the workflow writes it",
    )
    p.add_argument(
        "--landmarks",
        type=Path,
        required=True,
        help="the sequence's landmark track (CSV); --method dense: its annotated frame will do",
    )
    p.add_argument(
        "--method",
        choices=["tps", "dense"],
        default=None,
        help="TPS from every frame's landmarks, or the dense map (default: register.method)",
    )
    p.add_argument(
        "--annotated-frame",
        type=int,
        default=None,
        help="--method dense: the annotated frame (default: the --landmarks file's only one)",
    )
    p.add_argument(
        "--mask",
        type=Path,
        required=True,
        help="registration mask OBJ (its <stem>_landmarks.csv beside it); made if absent",
    )
    p.add_argument(
        "--reference",
        type=Path,
        default=None,
        help="clean folder to cut a new mask from (default: CLEAN_DIR)",
    )
    p.add_argument(
        "--annotation", type=Path, default=None, help="that sequence's annotated frame (one)"
    )
    p.add_argument(
        "--frames",
        default=None,
        help="frames START:STOP into one chunk folder OUTPUT (default: every frame, into "
        "OUTPUT/NNNN/ chunk folders as the workflow writes them)",
    )
    p.add_argument("--texture-size", type=int, default=None, help="registered texture side, px")
    p.add_argument("-o", "--output", type=Path, required=True, help="folder of registered frames")
    p.set_defaults(func=cmd_register)

    p = sub.add_parser("aam", help="build a 3D AAM of registered frames (thesis 6.3)")
    _add_preset(p)
    p.add_argument(
        "chunk_dirs", type=Path, nargs="+", help="registered chunk folders (with qc.csv)"
    )
    p.add_argument("--mask", type=Path, required=True, help="the registration mask OBJ")
    p.add_argument("--energy", type=float, default=None, help="energy kept (default: config)")
    p.add_argument("--bvectors", type=Path, default=None, help="write the b-vectors (CSV)")
    p.add_argument("-o", "--output", type=Path, required=True, help="model file (.npz)")
    p.set_defaults(func=cmd_aam)

    p = sub.add_parser("demosaic", help="colour-reconstruct a raw Bayer image (thesis 3.2.1)")
    p.add_argument("input", type=Path, help="raw single-channel image (BMP, PNG, TIFF)")
    p.add_argument("output", type=Path, help="RGB image to write")
    p.add_argument("--pattern", default="RG", choices=["RG", "BG", "GR", "GB"])
    p.add_argument("--method", default="bilinear", choices=["bilinear", "vng", "ea"])
    p.set_defaults(func=cmd_demosaic)

    p = sub.add_parser(
        "annotate",
        help="place the 28 landmarks of sequences in the browser (127.0.0.1)",
        description="Serve the browser landmarking tool on 127.0.0.1 only and print the "
        "URL to open (with its token). On a remote machine, run `ssh -L 8765:localhost:8765 "
        "HOST` on your own computer first (with --port N: N on both sides, as the server "
        "checks the Host its page was opened with) and open the printed URL there.",
    )
    p.add_argument("data_root", type=Path, help="data root with manifest.yaml")
    p.add_argument("--port", type=int, default=8765, help="port (0: any free port)")
    p.add_argument(
        "--clean-dir",
        type=Path,
        default=None,
        help="show the workflow's cleaned frames (work/<preset>/clean) instead of raw ones",
    )
    p.add_argument("--reference", type=Path, default=None, help="reference OBJ for auto-init")
    p.add_argument("--reference-landmarks", type=Path, default=None, help="its 28 landmarks (CSV)")
    p.set_defaults(func=cmd_annotate)

    p = sub.add_parser(
        "ratings",
        help="analyse the perceptual studies' data files (experiments 2 and 4, thesis 7.5, 7.8)",
    )
    p.add_argument(
        "ratings",
        nargs="+",
        help="the study's downloaded CSVs: files, folders of them (JATOS exports too) or globs",
    )
    p.add_argument(
        "--min-seconds",
        type=float,
        default=None,
        help="discard trials shorter than this, s (default: each experiment's shortest video)",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="folder for the tables")
    p.set_defaults(func=cmd_ratings)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit status.

    Every error ends in one line on stderr, never a traceback. A bad input, configuration
    or file (the library's errors, which name the file, ``OSError``, and a ``ValueError``
    of a stage, prefixed with the command's input files) exits with 2; any other exception
    (a bug) exits with 1, naming the input files. ``FOURDFACE_TRACEBACK=1`` re-raises those
    two kinds with their traceback.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 0
    try:
        return func(args)
    except (FourDFaceError, OSError) as exc:
        print(f"fourdface {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:
        if os.environ.get("FOURDFACE_TRACEBACK"):
            raise
        inputs = ", ".join(
            str(value)
            for key, value in vars(args).items()
            if isinstance(value, Path) and key not in ("output", "out", "report")
        )
        if isinstance(exc, ValueError):
            print(f"fourdface {args.command}: error: {inputs}: {_one_line(exc)}", file=sys.stderr)
            return 2
        print(
            f"fourdface {args.command}: internal error on {inputs or '-'}: "
            f"{type(exc).__name__}: {_one_line(exc)} (a bug: please report it; "
            "FOURDFACE_TRACEBACK=1 shows where)",
            file=sys.stderr,
        )
        return 1


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line."""
    return " ".join(str(exc).splitlines()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())
