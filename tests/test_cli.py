"""The fourdface command."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fourdface import __version__
from fourdface.cli import main
from fourdface.config import load_config


def test_version(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"fourdface {__version__}"


def test_help_lists_the_subcommands(capsys) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("config", "manifest", "synth", "inspect", "clean", "demosaic"):
        assert command in out


def test_console_script_is_installed() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "fourdface.cli", "--version"], capture_output=True, text=True
    )
    assert result.returncode == 0
    assert __version__ in result.stdout


def test_config_prints_one_key(capsys) -> None:
    assert main(["config", "--preset", "tiny", "synth.fps"]) == 0
    assert capsys.readouterr().out.strip() == str(load_config(preset="tiny")["synth"]["fps"])


def test_config_bad_preset_is_an_error(capsys) -> None:
    assert main(["config", "--preset", "huge"]) == 2
    assert "unknown preset 'huge'" in capsys.readouterr().err


def test_manifest_summary(capsys) -> None:
    assert main(["manifest", "--preset", "default"]) == 0
    out = capsys.readouterr().out
    assert "psych: 42 sequences" in out
    assert "convo: 12 sequences" in out
