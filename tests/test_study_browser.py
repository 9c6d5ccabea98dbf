"""The perceptual study as a jsPsych experiment (issue #25), in headless Chromium.

A study folder is built (``fourdface.stages.study.study_folder``, jsPsych from the npm
registry) from a small design and videos the test writes itself, served over HTTP, and
run end to end by jsPsych's simulation mode for two participants in two groups; their
downloaded CSVs go through ``fourdface ratings``. The page is also driven by hand up to a
trial, whose screenshot goes to ``/tmp/study_trial.png``. The slow test builds the
``tiny`` preset's study through the workflow rule and runs it the same way. Skips, saying
why, where npm, Chromium, chromedriver or selenium is absent.
"""

from __future__ import annotations

import io
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from browser import headless_chrome

from fourdface.experiments.study import STUDY_COLUMNS, stimulus_design, study_trials
from fourdface.io.study import stimulus_sources
from fourdface.render.video import write_video
from fourdface.stages.study import study_folder

SCREENSHOT = Path("/tmp/study_trial.png")
LEVELS = [30, 70, 100, 130, 170]


def _npm_or_skip() -> str:
    npm = shutil.which("npm")
    if npm is None:
        pytest.skip("npm not installed: the study would load jsPsych from a CDN, unreachable here")
    return npm


def _design() -> pd.DataFrame:
    """Eight psych smiles (two subjects x D/ND x two) over 4 groups: 12 trials each."""
    units = pd.DataFrame(
        [(f"{s}_{t}_{i:02d}", s, t) for s in "AB" for t in ("D", "ND") for i in (1, 2)],
        columns=["smile", "subject", "smile_type"],
    )
    return stimulus_design(units, dataset="psych", n_groups=4, amplitudes=LEVELS, seed=0)


def _clip(path: Path, seed: int, n_frames: int = 10) -> None:
    rng = np.random.default_rng(seed)
    base = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    frames = (np.roll(base, 3 * i, axis=1) for i in range(n_frames))
    write_video(path, frames, fps=10)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> tuple[Path, pd.DataFrame]:
    """A built study folder of :func:`_design` and the design."""
    npm = _npm_or_skip()
    root = tmp_path_factory.mktemp("study")
    design = _design()
    design.to_csv(root / "study_design.csv", index=False)
    clips = [root / "a.mp4", root / "b.mp4"]
    for i, clip in enumerate(clips):
        _clip(clip, i)
    for i, path in enumerate(stimulus_sources(study_trials(design), root / "videos").values()):
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(clips[i % 2], path)
    examples = {"realistic": clips[0], "unrealistic": clips[1]}
    out = root / "psych"
    study_folder(
        root / "study_design.csv",
        "psych",
        root / "videos",
        examples,
        out,
        npm_cache=root / "npm",
        npm=npm,
    )
    return out, design


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    with headless_chrome(
        tmp_path_factory.mktemp("profile"),
        "1100,900",
        flags=["--autoplay-policy=no-user-gesture-required"],
        prefs={"download.prompt_for_download": False},
    ) as chrome:
        yield chrome


class Served:
    """``python -m http.server`` in a folder, as the docs tell a user to run it."""

    def __init__(self, folder: Path) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-u", "-m", "http.server", "0", "--bind", "127.0.0.1"],
            cwd=folder,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        line = self.process.stdout.readline()
        port = re.search(r"port (\d+)", line)
        assert port, line
        self.url = f"http://127.0.0.1:{port.group(1)}/"

    def __enter__(self) -> Served:
        return self

    def __exit__(self, *exc) -> None:
        self.process.terminate()
        self.process.wait(timeout=10)


def _wait(predicate, timeout: float = 60.0, what: str = "condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def _definition(folder: Path) -> dict:
    text = (folder / "study.js").read_text()
    return json.loads(text[text.index("{") : text.rindex("}") + 1])


def simulate_participants(browser, folder: Path, groups: dict[str, int], downloads: Path) -> Path:
    """Run the study at ``folder`` in jsPsych's data-only simulation for each
    ``participant -> group``; the folder their downloaded CSVs land in, ``downloads``."""
    downloads.mkdir(parents=True, exist_ok=True)
    browser.execute_cdp_cmd(
        "Browser.setDownloadBehavior", {"behavior": "allow", "downloadPath": str(downloads)}
    )
    with Served(folder) as served:
        for participant, group in groups.items():
            browser.get(f"{served.url}?group={group}&participant={participant}&simulate=data-only")
            _wait(
                lambda: browser.execute_script("return window.fourdfaceDone === true"), 120, "end"
            )
            name = f"fourdface_{_definition(folder)['dataset']}_group{group}_{participant}.csv"
            _wait(lambda n=name: (downloads / n).is_file(), 30, f"download {name}")
    return downloads


def check_study_files(folder: Path) -> dict:
    """Every file the page loads exists; the study's definition."""
    html = (folder / "index.html").read_text()
    for src in re.findall(r'(?:src|href)="([^"]+)"', html):
        assert (folder / src).is_file(), src
    assert "unpkg" not in html  # jsPsych from the npm registry, copied beside the page
    for bundle in (folder / "lib").glob("*/index.browser.min.js"):
        assert list(bundle.parent.glob("LICEN*")), f"no licence beside {bundle}"
    definition = _definition(folder)
    for trials in definition["groups"].values():
        for trial in trials:
            assert (folder / trial["video"]).is_file(), trial["video"]
    for example in definition["examples"]:
        assert (folder / example["video"]).is_file()
    return definition


def check_downloads(downloads: Path, design: pd.DataFrame, groups: dict[str, int]) -> pd.DataFrame:
    """Each participant's CSV: the study's columns, their group's trials in order, every
    rated trial's questions; the trial count per group as ``study_design.csv`` says."""
    frames = []
    for participant, group in groups.items():
        table = pd.read_csv(next(downloads.glob(f"*_group{group}_{participant}.csv")))
        assert list(table.columns) == list(STUDY_COLUMNS)
        rows = design[(design["dataset"] == table["dataset"].iloc[0]) & (design["group"] == group)]
        n_trials = (rows["experiment"] == 2).sum() + (rows["experiment"] == 4).sum() // 2
        assert table["position"].nunique() == n_trials == table["n_trials"].iloc[0]
        per_trial = table.groupby("position")["question"].apply(sorted)
        e2 = table.groupby("position")["experiment"].first() == 2
        assert (per_trial[e2].map(tuple) == ("expression", "image")).all()
        assert (per_trial[~e2].map(tuple) == ("similarity",)).all()
        expected = study_trials(rows)["stimulus"].tolist()
        assert table.drop_duplicates("position")["stimulus"].tolist() == expected
        assert table["rating"].between(1, 4).all() and (table["seconds"] > 0).all()
        assert (table["participant"] == participant).all() and (table["group"] == group).all()
        frames.append(table)
    return pd.concat(frames)


def analyse(downloads: Path, out: Path, participants: dict[str, int]) -> None:
    """``fourdface ratings`` on the folder of downloads writes the tables of each data set,
    with all of its ``participants``."""
    run = subprocess.run(
        [sys.executable, "-m", "fourdface.cli", "ratings", str(downloads), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stdout + run.stderr
    numbers = {"psych": ("7_9", "7_17"), "convo": ("7_13", "7_18")}
    for dataset, n in participants.items():
        levels = pd.read_csv(out / f"table{numbers[dataset][0]}_{dataset}_expression.csv")
        assert levels["level"].astype(str).tolist()[:5] == ["30", "70", "100", "130", "170"]
        assert (levels["n_participants"].iloc[:5] == n).all()
        similarity = pd.read_csv(out / f"table{numbers[dataset][1]}_{dataset}_similarity.csv")
        assert similarity.set_index("group").loc["all", "n_participants"] == n


def test_study_runs_in_chromium(study, browser, tmp_path) -> None:
    folder, design = study
    definition = check_study_files(folder)
    assert definition["rotation"] == [1, 2, 3, 4]
    groups = {"sim1": 1, "sim2": 3}
    downloads = simulate_participants(browser, folder, groups, tmp_path / "downloads")
    check_downloads(downloads, design, groups)
    analyse(downloads, tmp_path / "tables", {"psych": 2})


FAKE_JATOS = """
// A stand-in for the jatos.js JATOS serves: records what the study calls.
const blank = '{"batch": {}, "appended": [], "ended": 0}';
window.fake = JSON.parse(localStorage.getItem("fake") || blank);
function keep() { localStorage.setItem("fake", JSON.stringify(window.fake)); }
window.jatos = {
  workerId: 1000 + window.fake.ended,
  onLoad: (callback) => setTimeout(callback, 0),
  batchSession: {
    get: (key) => window.fake.batch[key],
    set: (key, value) => { window.fake.batch[key] = value; keep(); return Promise.resolve(); },
  },
  appendResultData: (text) => {
    window.fake.appended.push(text);
    keep();
    return Promise.resolve();
  },
  endStudy: () => {
    window.fake.ended += 1;
    keep();
    window.fakeEnded = true;
    return Promise.resolve();
  },
};
"""


def test_study_under_jatos_rotates_groups_and_submits(study, browser, tmp_path) -> None:
    """Under JATOS (a ``/publix/`` URL with its jatos.js): no ``?group``, so the groups
    rotate through the batch session in the thesis's order; every trial's rows are
    appended to the result data; the study ends through JATOS, with no download."""
    folder, design = study
    served_root = tmp_path / "jatos"
    shutil.copytree(folder, served_root / "publix" / "study")
    (served_root / "publix" / "study" / "jatos.js").write_text(FAKE_JATOS)
    with Served(served_root) as served:
        for _ in range(2):
            browser.get(f"{served.url}publix/study/index.html?simulate=data-only")
            _wait(lambda: browser.execute_script("return window.fakeEnded === true"), 120, "end")
        fake = browser.execute_script("return window.fake")
        browser.execute_script("localStorage.removeItem('fake')")
    assert fake["ended"] == 2 and fake["batch"]["fourdface_next_group"] == 2
    lines = "".join(fake["appended"]).splitlines()
    header = ",".join(STUDY_COLUMNS)
    assert lines.count(header) == 2  # one header per participant, then their rows
    table = pd.read_csv(io.StringIO("\n".join(lines)))
    table = table[table["participant"] != "participant"]
    assert table.groupby("participant")["group"].first().astype(int).tolist() == [1, 2]
    for group, part in table.groupby("group"):
        rows = design[design["group"] == int(group)]
        e2, e4 = (rows["experiment"] == 2).sum(), (rows["experiment"] == 4).sum()
        assert len(part) == 2 * e2 + e4 // 2  # two ratings per exp-2 trial, one per exp-4


def test_trial_page_driven_by_hand(study, browser) -> None:
    """Consent, demographics (opted out of), instructions, the two examples, then a trial:
    its video plays and its two 4-point scales are on the page (screenshot); answering
    moves on to the group's second trial."""
    from selenium.webdriver.common.by import By

    folder, _ = study
    first, second = _definition(folder)["groups"]["2"][:2]

    def click(css: str) -> None:
        _wait(lambda: browser.find_elements(By.CSS_SELECTOR, css), 20, css)[0].click()

    with Served(folder) as served:
        browser.get(f"{served.url}?group=2&participant=byhand")
        click("#jspsych-html-button-response-btngroup button")  # I agree
        for i in range(3):
            click(
                f'input[name="jspsych-survey-multi-choice-response-{i}"][value="Prefer not to say"]'
            )
        click("#jspsych-survey-multi-choice-next")
        for _ in range(4):
            click("#jspsych-instructions-next")
        labels = []
        for _ in range(2):
            labels.append(
                _wait(
                    lambda: browser.find_elements(By.CSS_SELECTOR, ".fourdface-example-label"), 20
                )[0].text
            )
            click("#jspsych-video-button-response-btngroup button")
        assert labels == ["Example: realistic", "Example: unrealistic"]
        click("#jspsych-html-button-response-btngroup button")  # Start
        video = _wait(
            lambda: browser.find_elements(By.CSS_SELECTOR, "video.fourdface-stimulus"), 20
        )[0]
        assert video.get_attribute("data-stimulus") == first["stimulus"]
        assert video.get_attribute("src").endswith(first["video"])
        played = _wait(
            lambda: browser.execute_script(
                "const v = document.querySelector('video.fourdface-stimulus');"
                "return v.error ? 'error ' + v.error.code : (v.currentTime > 0 ? 'playing' : '');"
            ),
            20,
            "the video to play",
        )
        assert played == "playing"
        scales = browser.find_elements(By.CSS_SELECTOR, ".jspsych-survey-likert-opts")
        assert [s.get_attribute("data-name") for s in scales] == first["questions"]
        for scale in scales:
            options = scale.find_elements(By.CSS_SELECTOR, "input[type=radio]")
            assert len(options) == 4
        text = browser.find_element(By.ID, "jspsych-content").text
        for question in first["questions"]:
            labels = _definition(folder)["questions"][question]["labels"]
            assert labels[0] in text and labels[3] in text
        browser.save_screenshot(str(SCREENSHOT))
        for i in range(len(scales)):
            click(f'input[name="Q{i}"][value="2"]')
        click("#jspsych-survey-likert-next")
        _wait(
            lambda: browser.find_elements(
                By.CSS_SELECTOR, f'video[data-stimulus="{second["stimulus"]}"]'
            ),
            20,
            "the second trial",
        )


@pytest.mark.slow
def test_tiny_study_through_the_workflow(tiny_run, browser, tmp_path) -> None:
    """The `tiny` preset's studies built by the workflow's rules (their stimulus videos
    rendered), run for two participants of each, and analysed together."""
    from tiny_run import TINY, snakemake

    _npm_or_skip()
    results = TINY.results
    targets = [str(results / "study" / d / "index.html") for d in ("psych", "convo")]
    snakemake(tiny_run, targets, "--cores", "2")
    design = pd.read_csv(tiny_run / results / "stimuli/study_design.csv", dtype={"level": str})
    downloads = tmp_path / "downloads"
    for dataset, groups in (("psych", {"p1": 1, "p2": 4}), ("convo", {"c1": 1, "c2": 2})):
        folder = tiny_run / results / "study" / dataset
        check_study_files(folder)
        simulate_participants(browser, folder, groups, downloads)
        check_downloads(downloads, design, groups)
    analyse(downloads, tmp_path / "tables", {"psych": 2, "convo": 2})
