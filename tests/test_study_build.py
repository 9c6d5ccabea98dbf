"""The study folder's build (issue #25) without a browser or npm: its definition of the
trials, the CDN fallback, and a missing video named."""

from __future__ import annotations

import json
import shutil

import pandas as pd
import pytest

from fourdface.errors import FourDFaceError
from fourdface.experiments.study import stimulus_design, study_trials
from fourdface.io.jspsych import install_libraries, pinned_packages
from fourdface.io.study import stimulus_sources
from fourdface.stages.study import study_folder

LEVELS = [30, 70, 100, 130, 170]


def _design() -> pd.DataFrame:
    units = pd.DataFrame(
        {"smile": ["AB_1_C2_s01", "AC_1_C1_s02", "AB_1_C1_s02"], "subject": ["B", "A", "A"]}
    ).assign(smile_type="BC")
    return stimulus_design(units, dataset="convo", n_groups=2, amplitudes=LEVELS, seed=3)


@pytest.fixture
def videos(tmp_path):
    """The design's videos (one tiny clip copied) under ``tmp_path/videos``."""
    import numpy as np

    from fourdface.render.video import write_video

    clip = tmp_path / "clip.mp4"
    write_video(clip, (np.full((16, 32, 3), 40 * i, np.uint8) for i in range(5)), fps=10)
    design = _design()
    design.to_csv(tmp_path / "design.csv", index=False)
    for path in stimulus_sources(study_trials(design), tmp_path / "videos").values():
        path.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(clip, path)
    return tmp_path, {"realistic": clip, "unrealistic": clip}


def test_convo_study_without_npm_uses_the_pinned_cdn_versions(videos) -> None:
    root, examples = videos
    trials = study_folder(
        root / "design.csv", "convo", root / "videos", examples, root / "out", npm_cache=None
    )
    html = (root / "out" / "index.html").read_text()
    for name, version in pinned_packages().items():
        assert f"https://unpkg.com/{name}@{version}" in html
    assert not (root / "out" / "lib").exists()
    text = (root / "out" / "study.js").read_text()
    study = json.loads(text[text.index("{") : text.rindex("}") + 1])
    assert study["rotation"] == [1, 2]  # Convo 1 before Convo 2 (7.5)
    for group, block in trials.groupby("group"):
        shown = study["groups"][str(group)]
        assert [t["stimulus"] for t in shown] == block["stimulus"].tolist()
        assert all((root / "out" / t["video"]).is_file() for t in shown)
        layouts = {t["experiment"]: t["layout"] for t in shown}
        assert layouts == {2: "interaction", 4: "interaction_predicted"}
        assert {t["video_seconds"] for t in shown} == {0.5}
    assert pd.read_csv(root / "out" / "trials.csv")["source"].str.contains("videos").all()


def test_missing_video_is_named(videos) -> None:
    root, examples = videos
    gone = next((root / "videos" / "convo" / "interactions").glob("*.mp4"))
    gone.unlink()
    with pytest.raises(FourDFaceError, match=gone.name):
        study_folder(
            root / "design.csv", "convo", root / "videos", examples, root / "o", npm_cache=None
        )


def test_no_npm_means_no_libraries(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert install_libraries(tmp_path / "cache") is None
