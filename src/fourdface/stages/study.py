"""File-to-file entry points of ``workflow/rules/study.smk`` for the perceptual studies
themselves, as static jsPsych experiment folders (issue #25), and the analysis of their
data files. The stimulus videos are :mod:`fourdface.stages.stimuli`'s, jsPsych's files
:mod:`fourdface.io.jspsych`'.

Study folder (``results/study/<dataset>/``)
    ``index.html``, ``experiment.js``, ``study.css`` (the package's ``study_template``),
    ``study.js`` (the trials of every group, questions, scales, choices), ``trials.csv``,
    ``stimuli/`` and ``examples/`` (the videos), ``lib/`` (jsPsych and its plugins from
    the npm registry, each with its licence) and ``package.json`` (their pinned
    versions). Without ``npm`` the page loads the same versions from the unpkg CDN that
    jsPsych's documentation uses.
"""

from __future__ import annotations

import logging
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path

import imageio_ffmpeg
import pandas as pd

from fourdface import __version__
from fourdface.errors import FourDFaceError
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
from fourdface.io.figures import save_png
from fourdface.io.jspsych import (
    cdn_tags,
    copy_libraries,
    install_libraries,
    write_study_script,
    write_template,
)
from fourdface.io.study import read_ratings, read_study_design, stimulus_sources
from fourdface.io.tables import write_table

log = logging.getLogger(__name__)

PathLike = str | Path

OPT_OUT = "Prefer not to say"
LAYOUTS = {
    ("psych", 2): "single",
    ("psych", 4): "original_predicted",
    ("convo", 2): "interaction",
    ("convo", 4): "interaction_predicted",
}


def video_seconds(path: PathLike) -> float:
    """Length of a video, s (decoded by ffmpeg)."""
    _, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    return float(seconds)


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
    design = read_study_design(design_csv)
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
    write_study_script(out, dataset, definition)
    modules = install_libraries(npm_cache, npm) if npm_cache is not None else None
    tags = copy_libraries(modules, out / "lib") if modules is not None else cdn_tags()
    write_template(out, tags)
    table = trials.assign(
        source=trials["video"].map(lambda v: str(sources[v])),
        video_seconds=trials["video"].map(durations),
    )
    write_table(out / "trials.csv", table)
    log.info(
        "%s study: %d groups, %d trials, %d videos, jsPsych from %s",
        dataset,
        trials["group"].nunique(),
        len(trials),
        len(sources),
        "lib/ (npm)" if modules is not None else "the unpkg CDN",
    )
    return table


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
        write_table(out / f"{prefix}{name}.csv", table)
    write_table(out / f"{prefix}discarded.csv", pd.DataFrame([counts]))
    for dataset, figure in (("psych", "fig7_3"), ("convo", "fig7_9")):
        levels = {
            q: tables[name]
            for q in ("expression", "image")
            for name in tables
            if name.startswith("table") and name.endswith(f"_{dataset}_{q}")
        }
        if levels:
            save_png(
                plot_questions(levels, f"{prefix}{dataset}"),
                out / f"{prefix}{figure}_{dataset}_levels.png",
                dpi=100,
            )
    for question, figure in (("expression", "fig7_4"), ("image", "fig7_6")):
        level_name = next((n for n in tables if n.endswith(f"_psych_{question}")), None)
        details = next((n for n in tables if n.endswith(f"_psych_{question}_details")), None)
        if level_name and details:
            save_png(
                plot_levels(tables[level_name], tables[details], f"{prefix}{question}"),
                out / f"{prefix}{figure}_psych_{question}_groups.png",
                dpi=100,
            )
    return tables, counts
