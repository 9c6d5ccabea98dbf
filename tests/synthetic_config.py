"""A micro synthetic configuration for fast tests (a few frames per sequence)."""

from __future__ import annotations

import copy

import yaml

from fourdface.config import DEFAULT_CONFIG

MICRO = {
    "chunk_frames": 10,
    "synth": {
        "fps": 6,
        "vertices": 600,
        "atlas_size": 256,
        "texture_format": "bmp",
        "psych_validated": {"A": [1, 0, 1, 0], "B": [0] * 4, "C": [0, 1, 0, 0], "D": [0] * 4},
        "psych_duration_s": {"mean": 1.5, "sd": 0.1, "min": 1.2, "max": 1.8},
        "conversations": 1,
        "conversation_s": 4.0,
    },
}


def micro_raw() -> dict:
    raw = yaml.safe_load(DEFAULT_CONFIG.read_text())
    raw["presets"]["micro"] = copy.deepcopy(MICRO)
    return raw


def default_size_micro(psych_a: list[int]) -> dict:
    """The resolved micro configuration at the `default` preset's mesh, atlas and UTM
    sizes and frame rate, with subject A's validated psych smiles ``psych_a`` (D-closed,
    D-open, ND-closed, ND-open)."""
    from fourdface.config import resolve_config

    raw = micro_raw()
    micro = raw["presets"]["micro"]
    micro["synth"].update(vertices=3000, fps=10, atlas_size=768, texture_format="jpg")
    micro["synth"]["psych_validated"]["A"] = list(psych_a)
    micro["utm"] = {"size": 512}
    return resolve_config(raw, "micro")
