"""Run folders (fourdface.runs): every run's outputs in a folder of its own, so that the
default run, other presets and seeds, overrides and real data roots never overwrite each
other."""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

import pytest
import yaml
from check_roots import make_root
from tiny_run import REPO, SNAKEMAKE, run_folder, workdir

from fourdface.cli import main
from fourdface.config import default_values, load_config, run_paths
from fourdface.errors import FourDFaceError
from fourdface.runs import changed_values, read_run_record, write_run_record


def test_the_default_run_keeps_the_top_level_folders() -> None:
    run = run_folder("default")
    assert run.is_default and run.record is None
    assert (run.data, run.work, run.results, run.logs) == (
        Path("data/synthetic/default"),
        Path("work/default"),
        Path("results"),
        Path("logs/default"),
    )


def test_a_preset_or_seed_is_named_and_shares_the_generator_data() -> None:
    tiny = run_folder("tiny")
    assert tiny.name == "synthetic-tiny-seed0"
    assert tiny.results == Path("runs/synthetic-tiny-seed0/results")
    assert tiny.data == Path("data/synthetic/tiny")  # the preset's own generator settings
    seed = run_folder("default", {"seed": 3})
    assert seed.name == "synthetic-default-seed3" and seed.changed == {"seed": 3}
    assert seed.data == Path("data/synthetic/default-seed3")


def test_an_override_gets_a_hash_and_generator_changes_their_own_data() -> None:
    control = run_folder("default", {"synth": {"duchenne": {"scale": 0.0}}})
    assert control.name.startswith("synthetic-default-seed0-") and len(control.name) == 32
    assert control.changed == {"synth.duchenne.scale": 0.0}
    assert control.data.name.startswith("default-seed0-")
    # downstream of the generator: the default run's data, a run folder of its own
    svm = run_folder("default", {"exp1": {"nu": [0.5]}})
    assert svm.data == Path("data/synthetic/default")
    assert svm.name not in (None, control.name)
    # the same override names the same folder; folder keys change nothing
    assert run_folder("default", {"exp1": {"nu": [0.5]}}).name == svm.name
    assert run_folder("default", {"work_dir": "elsewhere"}).is_default


def test_a_real_data_root_is_named_by_its_manifest_and_its_path(tmp_path) -> None:
    names = set()
    for folder in ("lab1", "lab2"):
        root = tmp_path / folder / "captures"
        root.mkdir(parents=True)
        (root / "manifest.yaml").write_text("name: My Lab 4D\n")
        run = run_folder("default", {"data_root": str(root)})
        assert run.data == root and run.name.startswith("My-Lab-4D-default-seed0-")
        names.add(run.name)
    assert len(names) == 2  # two roots of the same name stay apart


def test_changed_values_are_dotted_leaves() -> None:
    base = load_config(preset="default")
    other = load_config(preset="default", overrides={"register": {"method": "tps"}})
    assert changed_values(other, base) == {"register.method": "tps"}
    assert changed_values(base, base) == {}


def test_fourdface_runs_lists_each_run_and_what_it_changed(tmp_path, capsys) -> None:
    overrides = {"seed": 3, "aam": {"energy": 0.9}}
    config = load_config(preset="tiny", overrides=overrides)
    run = run_paths(config, default_values())
    record = write_run_record(run, config)
    (tmp_path / record).parent.mkdir(parents=True)
    record.rename(tmp_path / record)
    record.parent.rmdir()
    assert main(["runs", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines == [
        "default: results/, work/default/ (not run yet)",
        f"{run.root}/: preset=tiny, seed=3, aam.energy=0.9",
    ]


def test_a_run_record_reads_back_and_one_that_is_no_mapping_is_refused(tmp_path) -> None:
    record = tmp_path / "run.yaml"
    record.write_text(yaml.safe_dump({"run": "x", "changed": {"seed": 3}, "config": {}}))
    assert read_run_record(record) == {"run": "x", "changed": {"seed": 3}, "config": {}}
    record.write_text("")
    assert read_run_record(record) == {}
    record.write_text("- a list\n")
    with pytest.raises(FourDFaceError, match=r"run\.yaml: the run record is not a mapping"):
        read_run_record(record)


def _snapshot(root: Path) -> dict[str, tuple[str, int]]:
    """Every file of a working directory but Snakemake's own: its bytes' hash and mtime."""
    return {
        str(p.relative_to(root)): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mtime_ns)
        for p in root.rglob("*")
        if p.is_file() and ".snakemake" not in p.parts and p.name != "snakemake.out"
    }


@pytest.mark.slow
def test_runs_leave_each_others_outputs_unchanged(tmp_path) -> None:
    """Table 7.1 (from the annotations alone, no frame is cleaned) for the default run,
    the `tiny` preset, another seed and two data roots of one's own in one working
    directory: each run writes only under its own folders, and every file of the runs
    before it stays byte for byte (and mtime for mtime) as it was."""
    wd = workdir(tmp_path / "wd")
    roots = [make_root(tmp_path / lab / "captures") for lab in ("lab1", "lab2")]
    before: dict[str, tuple[str, int]] = {}
    runs = [("default", {}), ("tiny", {}), ("tiny", {"seed": 1})]
    runs += [("default", {"data_root": str(root)}) for root in roots]
    captures = [_snapshot(root) for root in roots]
    for preset, overrides in runs:
        run = run_paths(load_config(preset=preset, overrides=overrides), default_values())
        pairs = [f"preset={preset}", *(f"{k}={v}" for k, v in overrides.items())]
        cmd = [*SNAKEMAKE, "-s", str(REPO / "Snakefile"), "--cores", "2", "table7_1"]
        done = subprocess.run(
            [*cmd, "--config", *pairs], cwd=wd, capture_output=True, text=True, timeout=600
        )
        assert done.returncode == 0, done.stdout + done.stderr
        after = _snapshot(wd)
        assert {k: after.get(k) for k in before} == before
        new = [Path(p) for p in set(after) - set(before)]
        mine = [run.work, run.results, run.logs] + ([run.root] if run.root else [])
        if overrides.get("data_root") is None:
            mine.append(run.data)  # a data root of one's own is only read
        assert new and all(any(p.is_relative_to(m) for m in mine) for p in new), new
        assert (wd / run.results / "tables" / "table7_1_sequences.csv").is_file()
        if run.record is not None:
            record = yaml.safe_load((wd / run.record).read_text())
            assert record["run"] == run.name and record["changed"] == dict(run.changed)
        before = after
    assert [_snapshot(root) for root in roots] == captures  # only read
