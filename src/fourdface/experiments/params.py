"""The experiments' parameters (config sections ``exp1`` .. ``exp4`` and ``interactions``,
thesis ch. 7), one frozen dataclass per section, read from the resolved configuration by
:class:`fourdface.config.Settings`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

SELECTIONS: tuple[str, ...] = ("nested", "per_subject")
"""Experiment 1's model selections (:mod:`fourdface.experiments.classify`)."""


@dataclass(frozen=True)
class Exp1Params:
    """The experiment-1 grid and its model selection (config ``exp1``, 7.3): polynomial
    degrees, numbers of PCs, whether the fit's mu values and the frame count enter the
    features, and the nu-SVM's nu and RBF gamma; ``selection`` one of :data:`SELECTIONS`."""

    degrees: tuple[int, ...]
    n_pcs: tuple[int, ...]
    use_mu: tuple[bool, ...]
    use_frames: tuple[bool, ...]
    nu: tuple[float, ...]
    gamma: tuple[float, ...]
    selection: str = "nested"

    @classmethod
    def from_mapping(cls, section: Mapping[str, Sequence]) -> Exp1Params:
        """From the ``exp1`` section of a resolved configuration."""
        return cls(
            degrees=tuple(int(d) for d in section["degrees"]),
            n_pcs=tuple(int(p) for p in section["n_pcs"]),
            use_mu=tuple(bool(m) for m in section["use_mu"]),
            use_frames=tuple(bool(f) for f in section["use_frames"]),
            nu=tuple(float(n) for n in section["nu"]),
            gamma=tuple(float(g) for g in section["gamma"]),
            selection=str(section.get("selection", "nested")),
        )


@dataclass(frozen=True)
class InteractionParams:
    """The ``interactions`` section (3.4, 6.5.2): an FC -> BC interaction's window
    (``window_s``, seconds) and whether only FACS-validated psych smiles are used."""

    window_s: float = 2.0
    validated_only: bool = True

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> InteractionParams:
        """From the resolved ``interactions`` section."""
        return cls(float(section["window_s"]), bool(section["validated_only"]))


@dataclass(frozen=True)
class Exp2Params:
    """The ``exp2`` section (7.5): polynomial ``degree`` on ``n_pcs`` PCs of each
    sequence's own AAM, the ``amplitudes`` and the ``durations`` (Fig. 6.10) it
    modifies, % of the original."""

    degree: int = 14
    n_pcs: int = 3
    amplitudes: tuple[float, ...] = (30, 70, 100, 130, 170)
    durations: tuple[float, ...] = (30, 70, 130, 170)

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> Exp2Params:
        """From the resolved ``exp2`` section."""
        return cls(
            int(section["degree"]),
            int(section["n_pcs"]),
            tuple(section["amplitudes"]),
            tuple(section["durations"]),
        )


@dataclass(frozen=True)
class Exp3Params:
    """The ``exp3`` section (7.6-7.7): the coupled model's ``degree`` and ``n_pcs``, the
    kNN's ``k`` and the ``imputation`` (``pc_by_pc``, the thesis's, shared with
    experiment 4)."""

    degree: int = 7
    n_pcs: int = 3
    k: int = 15
    imputation: str = "pc_by_pc"

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any]) -> Exp3Params:
        """From the resolved ``exp3`` section."""
        return cls(
            int(section["degree"]),
            int(section["n_pcs"]),
            int(section["k"]),
            str(section["imputation"]),
        )


@dataclass(frozen=True)
class Exp4Params:
    """The ``exp4`` section (7.8): the psych and convo models' degrees, ``n_pcs`` and
    ``k``; ``imputation`` is experiment 3's (``exp3.imputation``: the thesis imputes PC by
    PC in both, 7.6)."""

    psych_degree: int = 6
    convo_degree: int = 7
    n_pcs: int = 3
    k: int = 15
    imputation: str = "pc_by_pc"

    @classmethod
    def from_mapping(cls, section: Mapping[str, Any], imputation: str) -> Exp4Params:
        """From the resolved ``exp4`` section and ``exp3.imputation``."""
        return cls(
            int(section["psych_degree"]),
            int(section["convo_degree"]),
            int(section["n_pcs"]),
            int(section["k"]),
            str(imputation),
        )
