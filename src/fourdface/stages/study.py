"""File-to-file entry points of ``workflow/rules/study.smk``: the stimulus videos the
perceptual studies need beyond experiment 2's psych smiles (thesis 7.5, 7.8), and the
studies themselves as static jsPsych experiment folders (issue #25).

Videos (under ``results/videos/<dataset>/``)
    ``interactions/<bc_smile>_amplitude<L>.mp4``
        Experiment 2, convo (7.5): the frontchannel smile (its original polynomial fit)
        on the left, the backchannel smile at amplitude ``L`` % on the right, the
        interaction's offset kept; each side unprojected from its own sequence's AAM.
    ``predicted/<smile>_original_predicted.mp4``
        Experiment 4 (7.8): psych, the original smile (its polynomial fit) beside the
        predicted one (imputed from the other smiles); convo, the original interaction
        (frontchannel beside the original backchannel) above the predicted one
        (frontchannel beside the backchannel predicted from it); all from the
        all-sequences AAM.
    ``examples/realistic.mp4``, ``examples/unrealistic.mp4``
        The examples shown before the task (7.5), not among the rated videos: the first
        smile (convo: interaction) as captured (its registered frames) and at an
        amplitude beyond the rated ones (``study.example_amplitude``).

Study folder (``results/study/<dataset>/``)
    ``index.html``, ``experiment.js``, ``study.css`` (the package's ``study_template``),
    ``study.js`` (the trials of every group, questions, scales, choices), ``trials.csv``,
    ``stimuli/`` and ``examples/`` (the videos), ``lib/`` (jsPsych and its plugins from
    the npm registry, each with its licence) and ``package.json`` (their pinned
    versions). Without ``npm`` the page loads the same versions from the unpkg CDN that
    jsPsych's documentation uses.
"""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import numpy.typing as npt
import pandas as pd

from fourdface import __version__
from fourdface.errors import FourDFaceError
from fourdface.experiments.exp3 import build_coupled_model, build_one_sided_model
from fourdface.experiments.exp4 import predicted_vs_original
from fourdface.experiments.features import smile_curves
from fourdface.experiments.smiles import interaction_smiles
from fourdface.experiments.study import (
    AGE_RANGES,
    GENDERS,
    GROUP_ROTATION,
    NATIONALITIES,
    QUESTIONS,
    SCALES,
    STUDY_COLUMNS,
    questions_of,
    study_trials,
)
from fourdface.io.bvectors import read_bvectors
from fourdface.io.smiles import read_interactions, read_smile_table
from fourdface.model.aam import AAM
from fourdface.model.curves import unfeature
from fourdface.model.manipulate import amplitude_levels
from fourdface.model.procrustes import similarity_to
from fourdface.render.scene import Camera, SceneRenderer
from fourdface.render.video import render_frames, side_by_side, write_video
from fourdface.stages.model import RegisteredFrames
from fourdface.stages.register import registered_frame_paths
from fourdface.utm.render import dilate

log = logging.getLogger("fourdface.stages.study")

PathLike = str | Path
Frames = npt.NDArray[np.uint8]
"""``(F, h, w, 3) uint8`` rendered frames."""

TEMPLATE_FILES = ("index.html", "experiment.js", "study.css", "package.json")
LIBRARIES_MARK = "<!-- fourdface:libraries -->"
GLOBALS = {
    "@jspsych/plugin-html-button-response": "jsPsychHtmlButtonResponse",
    "@jspsych/plugin-instructions": "jsPsychInstructions",
    "@jspsych/plugin-preload": "jsPsychPreload",
    "@jspsych/plugin-survey-likert": "jsPsychSurveyLikert",
    "@jspsych/plugin-survey-multi-choice": "jsPsychSurveyMultiChoice",
    "@jspsych/plugin-video-button-response": "jsPsychVideoButtonResponse",
}
"""The plugins the experiment uses and the global name each browser bundle defines."""
OPT_OUT = "Prefer not to say"
STIMULUS_PANEL_PX = 256
"""Side of each face in the composite stimuli, pixels (two side by side: the 512-pixel
width of experiment 2's psych videos)."""
EXAMPLE_AMPLITUDE = 300.0
"""Amplitude of the unrealistic example, % (beyond the rated levels: 7.5 found 170 %
already rated below the scale's midpoint)."""
LAYOUTS = {
    ("psych", 2): "single",
    ("psych", 4): "original_predicted",
    ("convo", 2): "interaction",
    ("convo", 4): "interaction_predicted",
}


# ------------------------------------------------------------------------ rendering
def _fitted(B: npt.NDArray[np.float64], degree: int, n_pcs: int) -> npt.NDArray[np.float64]:
    """A smile's b-vectors with its first ``n_pcs`` curves replaced by their polynomial
    fit (amplitude 100 %, the "original" of 7.5 and 7.8)."""
    return amplitude_levels(B, degree, n_pcs, [100.0])[100.0]


def _with_rest(curves: npt.NDArray[np.float64], B: npt.NDArray[np.float64]) -> np.ndarray:
    """``(n, n_pcs)`` curves completed to full b-vectors by the modes after them at their
    mean over the original ``B`` (the sequence's identity, which the curves do not model)."""
    rest = B[:, curves.shape[1] :].mean(axis=0)
    return np.hstack([curves, np.broadcast_to(rest, (len(curves), len(rest)))])


def render_bvectors(
    model: AAM, sequences: Sequence[npt.ArrayLike], size: tuple[int, int]
) -> list[Frames]:
    """Render b-vector sequences of one AAM with one camera framing them all.

    Parameters
    ----------
    model
        The AAM.
    sequences
        ``(F_i, K)`` b-vectors each.
    size
        ``(width, height)`` of every frame, pixels (even).

    Returns
    -------
    list of numpy.ndarray
        ``(F_i, h, w, 3) uint8`` per sequence.
    """
    meshes = []
    for B in sequences:
        vertices, maps = model.unproject(np.atleast_2d(np.asarray(B, dtype=np.float64)))
        meshes.append((vertices, np.stack([dilate(m, model.valid, 3) for m in maps])))
    camera = Camera.fit(np.concatenate([v for v, _ in meshes]), size)
    with SceneRenderer(model.faces, model.uv, camera) as renderer:
        return [np.stack(list(render_frames(renderer, v, t))) for v, t in meshes]


def render_registered(
    model: AAM, registered: Sequence[PathLike], frames: Sequence[int], size: tuple[int, int]
) -> Frames:
    """The registered (captured) frames ``frames`` of a sequence, aligned to the AAM's
    reference by a similarity transform and rendered with a camera framing them."""
    wanted = {int(f) for f in frames}
    source = RegisteredFrames(
        [(npz, png) for f, npz, png in registered_frame_paths(registered) if f in wanted]
    )
    if len(source) == 0:
        raise FourDFaceError(f"no registered frame of {sorted(wanted)[:3]}... in {registered[0]}")
    shapes = np.concatenate(list(source.shapes()))
    aligned = np.stack([similarity_to(s, model.reference).apply(s) for s in shapes])
    textures = np.concatenate(list(source.textures()))
    camera = Camera.fit(aligned, size)
    with SceneRenderer(model.faces, model.uv, camera) as renderer:
        return np.stack(list(render_frames(renderer, aligned, textures)))


def _sequence_aam(
    models: Mapping[str, PathLike], bvectors: Mapping[str, PathLike], sequence: str
) -> tuple[AAM, dict]:
    if sequence not in models or sequence not in bvectors:
        raise FourDFaceError(f"no per-sequence AAM of sequence {sequence} among the inputs")
    return AAM.load(models[sequence]), read_bvectors(bvectors[sequence])


def interaction_videos(
    smiles_csv: PathLike,
    interactions_csv: PathLike,
    models: Mapping[str, PathLike],
    bvectors: Mapping[str, PathLike],
    out_dir: PathLike,
    *,
    levels: Sequence[float],
    degree: int,
    n_pcs: int,
    fps: float,
    panel: int = STIMULUS_PANEL_PX,
) -> pd.DataFrame:
    """Experiment 2's convo stimuli (7.5): per interaction and amplitude level, the
    frontchannel (original fit) beside the modified backchannel, offset kept.

    Parameters
    ----------
    smiles_csv, interactions_csv
        The convo smile and interaction tables.
    models, bvectors
        Per-sequence AAMs and b-vectors (rule ``aam_per_sequence``), by sequence name.
    out_dir
        Folder for ``<bc_smile>_amplitude<L>.mp4``.
    levels, degree, n_pcs
        Config ``exp2`` (a short smile is fitted at its frame count less one).
    fps
        Capture rate.
    panel
        Side of each half, pixels (even).

    Returns
    -------
    pandas.DataFrame
        One row per video: ``interaction, bc_smile, level, path, frames``.
    """
    smiles = read_smile_table(smiles_csv)
    pairs = read_interactions(interactions_csv)
    by_id = interaction_smiles(smiles, pairs).set_index("smile")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for pair in pairs.itertuples(index=False):
        fc, bc = by_id.loc[[pair.fc_smile]].reset_index(), by_id.loc[[pair.bc_smile]].reset_index()
        fc_model, fc_table = _sequence_aam(models, bvectors, pair.fc_sequence)
        (fc_B,) = smile_curves(fc, fc_table, source=str(bvectors[pair.fc_sequence]))
        (front,) = render_bvectors(fc_model, [_fitted(fc_B, degree, n_pcs)], (panel, panel))
        bc_model, bc_table = _sequence_aam(models, bvectors, pair.bc_sequence)
        (bc_B,) = smile_curves(bc, bc_table, source=str(bvectors[pair.bc_sequence]))
        modified = amplitude_levels(bc_B, degree, n_pcs, list(levels))
        backs = render_bvectors(bc_model, list(modified.values()), (panel, panel))
        for level, back in zip(modified, backs, strict=True):
            path = out / f"{pair.bc_smile}_amplitude{level:g}.mp4"
            n = write_video(path, side_by_side(front, back, int(pair.offset)), fps)
            rows.append(
                {
                    "interaction": pair.interaction,
                    "bc_smile": pair.bc_smile,
                    "level": level,
                    "path": path,
                    "frames": n,
                }
            )
    return pd.DataFrame(rows)


def predicted_videos(
    dataset: str,
    smiles_csv: PathLike,
    model_path: PathLike,
    bvectors_path: PathLike,
    out_dir: PathLike,
    *,
    exp4: Mapping,
    imputation: str,
    fps: float,
    panel: int = STIMULUS_PANEL_PX,
    interactions_csv: PathLike | None = None,
) -> pd.DataFrame:
    """Experiment 4's stimuli (7.8): the original beside the predicted sequence.

    Psych: every validated smile's polynomial fit (degree ``exp4.psych_degree``, the first
    ``exp4.n_pcs`` PCs) and its fit imputed PC by PC from the other smiles (k
    ``exp4.k``), side by side. Convo: per interaction, the original interaction
    (frontchannel fit beside backchannel fit, offset kept) above the predicted one (the
    backchannel predicted from the frontchannel by the coupled model, degree
    ``exp4.convo_degree``). The modes after the fitted PCs keep the original smile's
    mean. All from the all-sequences AAM; the original's frame count and normalisation
    are kept (they are not imputed, 7.6).

    Returns
    -------
    pandas.DataFrame
        One row per video: ``smile`` (convo: the backchannel), ``path``, ``frames``.
    """
    smiles = read_smile_table(smiles_csv)
    smiles = smiles[smiles["dataset"] == dataset]
    table = read_bvectors(bvectors_path)
    model = AAM.load(model_path)
    n_pcs, k = int(exp4["n_pcs"]), int(exp4["k"])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = (panel, panel)
    rows = []
    if dataset == "psych":
        degree = int(exp4["psych_degree"])
        one_sided = build_one_sided_model(
            smiles, table, degree=degree, n_pcs=n_pcs, source=str(bvectors_path)
        )
        _, predicted = predicted_vs_original(
            one_sided, "psych", smiles, k=k, imputation=imputation, dataset=dataset
        )
        original = one_sided.side("FC")
        by_id = smiles.set_index("smile")
        for i, smile in enumerate(one_sided.pairs["smile"]):
            (B,) = smile_curves(by_id.loc[[smile]].reset_index(), table, source=str(bvectors_path))
            pair = [_with_rest(unfeature(f, degree), B) for f in (original[i], predicted[i])]
            left, right = render_bvectors(model, pair, size)
            path = out / f"{smile}_original_predicted.mp4"
            rows.append(
                {
                    "smile": smile,
                    "path": path,
                    "frames": write_video(path, side_by_side(left, right, 0), fps),
                }
            )
        return pd.DataFrame(rows)
    if interactions_csv is None:
        raise FourDFaceError("convo's predicted videos need the interaction table")
    pairs = read_interactions(interactions_csv)
    convo = interaction_smiles(smiles, pairs)
    degree = int(exp4["convo_degree"])
    coupled = build_coupled_model(
        convo, pairs, table, degree=degree, n_pcs=n_pcs, source=str(bvectors_path)
    )
    _, predicted = predicted_vs_original(coupled, "BC", convo, k=k, imputation=imputation)
    fc_features, bc_features = coupled.side("FC"), coupled.side("BC")
    by_id = convo.set_index("smile")
    for i, pair in enumerate(coupled.pairs.itertuples(index=False)):
        fc_B, bc_B = smile_curves(
            by_id.loc[[pair.fc_smile, pair.bc_smile]].reset_index(),
            table,
            source=str(bvectors_path),
        )
        front = _with_rest(unfeature(fc_features[i], degree), fc_B)
        backs = [_with_rest(unfeature(f, degree), bc_B) for f in (bc_features[i], predicted[i])]
        fc, bc, bc_predicted = render_bvectors(model, [front, *backs], size)
        offset = int(pair.offset)
        frames = (
            np.concatenate([a, b], axis=0)
            for a, b in zip(
                side_by_side(fc, bc, offset), side_by_side(fc, bc_predicted, offset), strict=True
            )
        )
        path = out / f"{pair.bc_smile}_original_predicted.mp4"
        rows.append(
            {"smile": pair.bc_smile, "path": path, "frames": write_video(path, frames, fps)}
        )
    return pd.DataFrame(rows)


def study_examples(
    dataset: str,
    smiles_csv: PathLike,
    models: Mapping[str, PathLike],
    bvectors: Mapping[str, PathLike],
    registered: Mapping[str, Sequence[PathLike]],
    realistic: PathLike,
    unrealistic: PathLike,
    *,
    degree: int,
    n_pcs: int,
    fps: float,
    amplitude: float = EXAMPLE_AMPLITUDE,
    panel: int = STIMULUS_PANEL_PX,
    interactions_csv: PathLike | None = None,
) -> None:
    """The examples shown before the task (7.5): the data set's first smile (convo: its
    first interaction) as captured, its registered frames rendered (realistic), and with
    its first ``n_pcs`` curves at ``amplitude`` %, beyond the rated levels (unrealistic).

    Parameters
    ----------
    models, bvectors, registered
        Per-sequence AAMs, b-vectors and registered chunk folders, by sequence name.
    realistic, unrealistic
        The two MP4s to write.
    """
    smiles = read_smile_table(smiles_csv)
    smiles = smiles[(smiles["dataset"] == dataset) & smiles["validated"].astype(bool)]
    size = (panel, panel)

    def both(row: pd.Series) -> tuple[Frames, Frames]:
        model, table = _sequence_aam(models, bvectors, row["sequence"])
        frames, _ = table[(dataset, row["sequence"])]
        inside = frames[(frames >= row["start"]) & (frames < row["stop"])]
        (B,) = smile_curves(pd.DataFrame([row]), table, source=str(bvectors[row["sequence"]]))
        captured = render_registered(model, registered[row["sequence"]], inside, size)
        (extreme,) = render_bvectors(
            model, [amplitude_levels(B, degree, n_pcs, [amplitude])[amplitude]], size
        )
        return captured, extreme

    if dataset == "psych":
        if smiles.empty:
            raise FourDFaceError(f"{smiles_csv}: no validated psych smile for the examples")
        captured, extreme = both(smiles.iloc[0])
        write_video(realistic, captured, fps)
        write_video(unrealistic, extreme, fps)
        return
    if interactions_csv is None:
        raise FourDFaceError("convo's examples need the interaction table")
    pair = read_interactions(interactions_csv).iloc[0]
    (fc_real, _), (bc_real, bc_extreme) = (
        both(smiles[smiles["smile"] == name].iloc[0])
        for name in (pair["fc_smile"], pair["bc_smile"])
    )
    offset = int(pair["offset"])
    write_video(realistic, side_by_side(fc_real, bc_real, offset), fps)
    write_video(unrealistic, side_by_side(fc_real, bc_extreme, offset), fps)


# --------------------------------------------------------------------- the study folder
def template_dir() -> Path:
    """The package's study template (``fourdface/study_template``)."""
    return Path(str(resources.files("fourdface") / "study_template"))


def pinned_packages() -> dict[str, str]:
    """``package -> version`` of the template's ``package.json``."""
    spec = json.loads((template_dir() / "package.json").read_text())
    return dict(spec["dependencies"])


def install_libraries(cache: PathLike, npm: str | None = None) -> Path | None:
    """Install the template's pinned packages from the npm registry into ``cache``.

    Returns
    -------
    pathlib.Path or None
        ``cache/node_modules``; ``None`` (with one log line) where there is no ``npm``.
        An installation already there with the pinned versions is reused.

    Raises
    ------
    FourDFaceError
        If npm fails (its last output lines in the message).
    """
    npm = npm or shutil.which("npm")
    cache = Path(cache)
    modules = cache / "node_modules"
    if npm is None:
        log.warning("npm not found: the study loads jsPsych from the unpkg CDN instead")
        return None
    wanted = pinned_packages()
    if all(_installed_version(modules, name) == v for name, v in wanted.items()):
        return modules
    cache.mkdir(parents=True, exist_ok=True)
    shutil.copy2(template_dir() / "package.json", cache / "package.json")
    run = subprocess.run(
        [npm, "install", "--no-audit", "--no-fund", "--ignore-scripts", "--omit=dev"],
        cwd=cache,
        capture_output=True,
        text=True,
        check=False,
    )
    if run.returncode != 0:
        tail = " ".join((run.stdout + run.stderr).strip().splitlines()[-5:])
        raise FourDFaceError(f"npm install in {cache} failed: {tail}")
    for name, version in wanted.items():
        if _installed_version(modules, name) != version:
            raise FourDFaceError(
                f"npm installed {name} {_installed_version(modules, name)}, not {version}"
            )
    return modules


def _installed_version(modules: Path, name: str) -> str | None:
    spec = modules / name / "package.json"
    return json.loads(spec.read_text()).get("version") if spec.is_file() else None


def _licence_files(package: Path) -> list[Path]:
    return sorted(
        p
        for p in package.iterdir()
        if p.is_file() and p.name.lower().startswith(("licen", "copying"))
    )


def copy_libraries(modules: Path, lib: Path) -> list[str]:
    """Copy jsPsych's and each plugin's browser bundle into ``lib/<package>/`` with its
    licence: the package's licence file, or (jsPsych's npm packages ship none) a
    ``LICENSE.txt`` naming the licence, author and homepage their ``package.json``
    declares. The packages the bundles include (jsPsych's dependencies) get theirs too.

    Returns
    -------
    list of str
        The ``<script>``/``<link>`` tags of ``index.html``, paths relative to the folder.
    """
    tags = []
    bundled: set[str] = set()
    for name, version in pinned_packages().items():
        package = modules / name
        target = lib / name.replace("@jspsych/", "")
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy2(package / "dist" / "index.browser.min.js", target / "index.browser.min.js")
        rel = target.relative_to(lib.parent).as_posix()
        if name == "jspsych":
            shutil.copy2(package / "css" / "jspsych.css", target / "jspsych.css")
            tags.insert(0, f'<link rel="stylesheet" href="{rel}/jspsych.css" />')
            tags.insert(1, f'<script src="{rel}/index.browser.min.js"></script>')
        else:
            tags.append(f'<script src="{rel}/index.browser.min.js"></script>')
        _write_licence(package, target, version)
        spec = json.loads((package / "package.json").read_text())
        bundled.update(spec.get("dependencies", {}))
    for name in sorted(bundled - set(pinned_packages())):
        package = modules / name
        if package.is_dir():
            target = lib / "bundled" / name
            target.mkdir(parents=True, exist_ok=True)
            _write_licence(package, target, _installed_version(modules, name) or "")
    return tags


def _write_licence(package: Path, target: Path, version: str) -> None:
    found = _licence_files(package)
    for path in found:
        shutil.copy2(path, target / path.name)
    if not found:
        spec = json.loads((package / "package.json").read_text())
        author = spec.get("author")
        author = author.get("name") if isinstance(author, dict) else author
        (target / "LICENSE.txt").write_text(
            f"{spec['name']} {version}\n"
            f"Licence: {spec.get('license', 'not declared')} (as declared in the package's "
            "package.json; the npm package ships no licence file)\n"
            f"Author: {author or 'not declared'}\n"
            f"Homepage: {spec.get('homepage', '')}\n"
            f"Repository: {json.dumps(spec.get('repository', ''))}\n"
        )


def cdn_tags() -> list[str]:
    """The ``<script>``/``<link>`` tags that load the pinned versions from unpkg (the
    links of jsPsych's documentation)."""
    packages = pinned_packages()
    base = f"https://unpkg.com/jspsych@{packages['jspsych']}"
    tags = [
        f'<link rel="stylesheet" href="{base}/css/jspsych.css" />',
        f'<script src="{base}"></script>',
    ]
    tags += [
        f'<script src="https://unpkg.com/{n}@{v}"></script>'
        for n, v in packages.items()
        if n != "jspsych"
    ]
    return tags


def video_seconds(path: PathLike) -> float:
    """Length of a video, s (decoded by ffmpeg)."""
    _, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    return float(seconds)


def stimulus_sources(trials: pd.DataFrame, videos: PathLike) -> dict[str, Path]:
    """Where the workflow renders each trial's video, under ``results/videos``.

    Psych experiment 2: ``psych/<smile>_amplitude<L>.mp4`` (rule ``amplitude_videos``);
    convo experiment 2: ``convo/interactions/<bc_smile>_amplitude<L>.mp4``; experiment 4:
    ``<dataset>/predicted/<smile>_original_predicted.mp4``.

    Returns
    -------
    dict
        Trial ``video`` name -> source path.
    """
    root = Path(videos)
    out = {}
    for trial in trials.itertuples(index=False):
        folder = root / trial.dataset
        if int(trial.experiment) == 4:
            out[trial.video] = folder / "predicted" / f"{trial.smile}_original_predicted.mp4"
        elif trial.dataset == "convo":
            out[trial.video] = folder / "interactions" / f"{trial.smile}_amplitude{trial.level}.mp4"
        else:
            out[trial.video] = folder / f"{trial.smile}_amplitude{trial.level}.mp4"
    return out


def study_texts(dataset: str, n_groups: int) -> dict:
    """Consent, demographics, instructions and start pages of a data set's study."""
    layout = (
        "side by side" if dataset == "psych" else "the original interaction above the predicted one"
    )
    what = (
        "short videos of synthesised 3D faces smiling"
        if dataset == "psych"
        else "short videos of two synthesised 3D faces in conversation: the person on the "
        "left smiles (the frontchannel) and the person on the right responds (the backchannel)"
    )
    judged = "the smile" if dataset == "psych" else "the backchannel (the face on the right)"
    return {
        "consent": (
            "<h2>Perceptual study of synthesised facial expressions</h2>"
            f"<p>You will watch {what}, and rate each of them. The study takes about 15 "
            "minutes. Taking part is voluntary; you may stop at any time by closing this "
            "page, and then none of your answers is kept.</p>"
            "<p>We record your ratings, the time you spend on each video, and, if you choose "
            "to give them, your gender, age range and nationality. No name, e-mail or other "
            "identifying information is recorded.</p>"
            "<p>Do you agree to take part?</p>"
        ),
        "demographics": (
            f"<p>A few questions about you (each can be answered with &ldquo;{OPT_OUT}&rdquo;).</p>"
        ),
        "instructions": [
            f"<p>In this study you will watch {what}.</p>"
            "<p>After each video you answer on a 4-point scale. There are no right or wrong "
            "answers: we are interested in your impression.</p>",
            "<p>For most videos you rate two things about "
            f"{judged}:</p><ul><li><b>Expression realism</b>: how realistic the facial "
            "expression looks, from (1) Not at all realistic to (4) Highly realistic;</li>"
            "<li><b>Image quality</b>: how realistic the video itself looks (the rendering of "
            "the face), on the same scale.</li></ul>",
            "<p>Some videos show an <b>original</b> sequence and a <b>predicted</b> one "
            f"({layout}). "
            "For these you rate how similar the predicted expression is to the original, from "
            "(1) Very dissimilar to (4) Very similar.</p>",
            "<p>First you will see two examples: a realistic sequence and an unrealistic one. "
            "They are not part of the rated videos.</p>",
        ],
        "begin": (
            "<p>The examples are over. You will now rate {n} videos. Each plays once "
            "automatically; you can replay it with its controls before answering.</p>"
        ),
        "n_groups": n_groups,
    }


def study_definition(
    design: pd.DataFrame, dataset: str, durations: Mapping[str, float], examples: Sequence[dict]
) -> dict:
    """The ``window.FOURDFACE_STUDY`` object of ``study.js``.

    Parameters
    ----------
    design
        The stimulus design (every data set; only ``dataset``'s rows are used).
    dataset
        ``psych`` or ``convo``.
    durations
        Trial ``video`` name -> its length, s.
    examples
        ``{"video", "label", "caption"}`` per example, ``video`` relative to the folder.
    """
    trials = study_trials(design[design["dataset"] == dataset])
    if trials.empty:
        raise FourDFaceError(f"the study design has no trials of data set {dataset!r}")
    groups = {}
    for group, block in trials.groupby("group", sort=True):
        groups[str(group)] = [
            {
                "stimulus": t.stimulus,
                "video": f"stimuli/{t.video}",
                "level": str(t.level),
                "experiment": int(t.experiment),
                "position": int(t.position),
                "video_seconds": round(float(durations[t.video]), 3),
                "questions": list(questions_of(t.experiment)),
                "layout": LAYOUTS[(dataset, int(t.experiment))],
            }
            for t in block.itertuples(index=False)
        ]
    rotation = [g for d, g in GROUP_ROTATION if d == dataset and str(g) in groups]
    rotation += [int(g) for g in groups if int(g) not in rotation]
    return {
        "dataset": dataset,
        "fourdface_version": __version__,
        "columns": list(STUDY_COLUMNS),
        "rotation": rotation,
        "groups": groups,
        "questions": {
            name: {"prompt": prompt, "labels": list(SCALES[name])}
            for name, prompt in QUESTIONS.items()
        },
        "demographics": {
            "gender": list(GENDERS),
            "age_range": list(AGE_RANGES),
            "nationality": list(NATIONALITIES),
        },
        "opt_out": OPT_OUT,
        "examples": list(examples),
        "texts": study_texts(dataset, len(groups)),
    }


def study_folder(
    design_csv: PathLike,
    dataset: str,
    videos: PathLike,
    examples: Mapping[str, PathLike],
    out_dir: PathLike,
    *,
    npm_cache: PathLike | None,
    npm: str | None = None,
) -> pd.DataFrame:
    """Write a data set's study folder (see the module docstring).

    Parameters
    ----------
    design_csv
        ``results/stimuli/study_design.csv``.
    dataset
        ``psych`` or ``convo``.
    videos
        ``results/videos`` (see :func:`stimulus_sources`).
    examples
        ``{"realistic": mp4, "unrealistic": mp4}``.
    out_dir
        The folder; its ``stimuli``, ``examples`` and ``lib`` are replaced.
    npm_cache
        Where the npm packages are installed (kept between builds); ``None``: use the CDN.
    npm
        The npm executable (default: found on ``PATH``).

    Returns
    -------
    pandas.DataFrame
        The trials (:func:`~fourdface.experiments.study.study_trials` with the source and
        length of each video), also written as ``trials.csv``.

    Raises
    ------
    FourDFaceError
        If a video the design needs is missing, or npm fails.
    """
    design = pd.read_csv(design_csv, dtype={"level": str})
    trials = study_trials(design[design["dataset"] == dataset])
    sources = stimulus_sources(trials, videos)
    missing = sorted({str(p) for p in sources.values() if not p.is_file()})
    if missing:
        raise FourDFaceError(
            f"{design_csv}: {len(missing)} stimulus video(s) of the {dataset} study missing, "
            f"e.g. {missing[0]}"
        )
    out = Path(out_dir)
    for sub in ("stimuli", "examples", "lib"):
        shutil.rmtree(out / sub, ignore_errors=True)
    (out / "stimuli").mkdir(parents=True)
    (out / "examples").mkdir()
    durations = {}
    for name, source in sources.items():
        shutil.copy2(source, out / "stimuli" / name)
        durations[name] = video_seconds(source)
    captions = {
        "realistic": "A captured sequence: this is what a real expression looks like.",
        "unrealistic": "An exaggerated, synthesised sequence: an unrealistic expression.",
    }
    shown = []
    for label in ("realistic", "unrealistic"):
        shutil.copy2(examples[label], out / "examples" / f"{label}.mp4")
        shown.append({"video": f"examples/{label}.mp4", "label": label, "caption": captions[label]})
    definition = study_definition(design, dataset, durations, shown)
    (out / "study.js").write_text(
        "// Written by fourdface (stages/study.py): the trials of every group of the "
        f"{dataset} study.\nwindow.FOURDFACE_STUDY = {json.dumps(definition, indent=1)};\n"
    )
    modules = install_libraries(npm_cache, npm) if npm_cache is not None else None
    tags = copy_libraries(modules, out / "lib") if modules is not None else cdn_tags()
    template = template_dir()
    for name in TEMPLATE_FILES:
        text = (template / name).read_text()
        if name == "index.html":
            text = text.replace(LIBRARIES_MARK, "\n    ".join(tags))
        (out / name).write_text(text)
    table = trials.assign(
        source=trials["video"].map(lambda v: str(sources[v])),
        video_seconds=trials["video"].map(durations),
    )
    table.to_csv(out / "trials.csv", index=False)
    log.info(
        "%s study: %d groups, %d trials, %d videos, jsPsych from %s",
        dataset,
        trials["group"].nunique(),
        len(trials),
        len(sources),
        "lib/ (npm)" if modules is not None else "the unpkg CDN",
    )
    return table


# ------------------------------------------------------------------ the data files
def ratings_files(sources: Sequence[PathLike]) -> list[Path]:
    """The data files among ``sources``: files, folders (every ``*.csv`` below them, and
    JATOS's exported ``data.txt`` result files) and glob patterns.

    Raises
    ------
    FourDFaceError
        If a source matches no file.
    """
    import glob

    found: list[Path] = []
    for source in map(str, sources):
        path = Path(source)
        if path.is_dir():
            matches = sorted([*path.rglob("*.csv"), *path.rglob("data.txt")])
        elif path.is_file():
            matches = [path]
        else:
            matches = sorted(
                Path(p) for p in glob.glob(source, recursive=True) if Path(p).is_file()
            )
        if not matches:
            raise FourDFaceError(f"{source}: no ratings file (a CSV, a folder of them, or a glob)")
        found += matches
    return list(dict.fromkeys(found))


def read_ratings(sources: Sequence[PathLike]) -> pd.DataFrame:
    """Read and stack the study's data files (:func:`ratings_files`).

    A participant's rows found in two files (a download saved twice) count once.

    Returns
    -------
    pandas.DataFrame
        Their rows, :data:`~fourdface.experiments.study.RATING_COLUMNS` at least, plus
        ``file`` (where each row came from).

    Raises
    ------
    CaptureFormatError
        Naming the file that cannot be read or lacks a column.
    """
    from fourdface.errors import CaptureFormatError
    from fourdface.experiments.study import RATING_COLUMNS

    frames = []
    for path in ratings_files(sources):
        try:
            table = pd.read_csv(path, dtype={"participant": str, "level": str, "stimulus": str})
        except (OSError, ValueError) as exc:
            raise CaptureFormatError(path, f"cannot read the ratings ({exc})") from exc
        missing = [c for c in RATING_COLUMNS if c not in table.columns]
        if missing:
            raise CaptureFormatError(path, f"not a study data file: no column {', '.join(missing)}")
        frames.append(table.assign(file=path.name))
    ratings = pd.concat(frames, ignore_index=True)
    keys = [
        c for c in ("participant", "dataset", "position", "stimulus", "question") if c in ratings
    ]
    return ratings.drop_duplicates(keys).reset_index(drop=True)


def write_ratings_analysis(
    sources: Sequence[PathLike], out_dir: PathLike, *, min_seconds: float | None = None
) -> tuple[dict[str, pd.DataFrame], dict[str, int]]:
    """Analyse the studies' data files into ``out_dir``: every table of
    :func:`~fourdface.experiments.study.analyse_study` as CSV, ``discarded.csv``, and
    Figures 7.3 (psych, per level), 7.4 and 7.6 (psych, per group), 7.9 (convo).

    Data from :func:`~fourdface.experiments.study.simulate_ratings` is analysed alike but
    every output name gets a ``SIMULATED_`` prefix.
    """
    from fourdface.experiments.study import analyse_study, plot_levels, plot_questions

    ratings = read_ratings(sources)
    tables, counts = analyse_study(ratings, min_seconds)
    prefix = "SIMULATED_" if "simulated" in ratings and ratings["simulated"].any() else ""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, table in tables.items():
        table.to_csv(out / f"{prefix}{name}.csv", index=False)
    pd.DataFrame([counts]).to_csv(out / f"{prefix}discarded.csv", index=False)
    for dataset, figure in (("psych", "fig7_3"), ("convo", "fig7_9")):
        levels = {
            q: tables[name]
            for q in ("expression", "image")
            for name in tables
            if name.startswith("table") and name.endswith(f"_{dataset}_{q}")
        }
        if levels:
            plot_questions(
                levels, out / f"{prefix}{figure}_{dataset}_levels.png", f"{prefix}{dataset}"
            )
    for question, figure in (("expression", "fig7_4"), ("image", "fig7_6")):
        level_name = next((n for n in tables if n.endswith(f"_psych_{question}")), None)
        details = next((n for n in tables if n.endswith(f"_psych_{question}_details")), None)
        if level_name and details:
            plot_levels(
                tables[level_name],
                tables[details],
                out / f"{prefix}{figure}_psych_{question}_groups.png",
                f"{prefix}{question}",
            )
    return tables, counts
