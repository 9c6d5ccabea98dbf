"""The smile table: which frames of which sequence are a smile, and of which kind (3.4, 6.5.2).

One row per smile (the contract every experiment builds on)::

    dataset, sequence, subject, smile, start, stop, duchenne, role, validated

``start``/``stop`` are frame indices of the sequence, ``stop`` exclusive. ``role`` is
``psych`` for a posed smile of the D/ND data set (3.4; the smile is the whole capture,
``start = 0``, ``stop = n_frames``, ``duchenne`` from ``psych/labels.csv``), ``FC`` for a
frontchannel smile and ``BC`` for a backchannel smile of a conversation (3.3.2;
``duchenne`` empty: unknown). A Smile annotation of a conversation side's ELAN file is a
frontchannel smile when it overlaps one of that file's Frontchannel annotations and a
backchannel smile when it overlaps one of its Backchannel annotations; a smile that
overlaps both or neither has no role and is left out (it is logged, not lost silently).

An *interaction* (6.5.2) is a frontchannel smile of one side and a backchannel smile of
the other side of the same conversation that starts no earlier than the frontchannel
smile and less than ``window_s`` seconds after it; its offset is the number of frames from
the frontchannel smile's start to the backchannel smile's start (6.6).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from fourdface.errors import CaptureFormatError
from fourdface.io.elan import EXPERIMENT_TIERS, EafAnnotations, ms_to_frame
from fourdface.io.manifest import Manifest
from fourdface.io.smiles import INTERACTION_COLUMNS, SMILE_COLUMNS

logger = logging.getLogger(__name__)


def psych_smiles(
    labels: pd.DataFrame,
    manifest: Manifest,
    *,
    validated_only: bool,
    source: str | Path = "psych/labels.csv",
) -> pd.DataFrame:
    """The psych smiles: one per capture listed in ``psych/labels.csv`` (3.4).

    Parameters
    ----------
    labels
        The labels table (:func:`fourdface.io.labels.read_labels`: ``subject, sequence``
        text, ``duchenne, validated`` booleans).
    manifest
        The data root's manifest; gives each sequence's frame count.
    validated_only
        Keep only the captures the FACS coder validated (the thesis's 42).
    source
        The labels file, named in errors.

    Returns
    -------
    pandas.DataFrame
        The smile table rows (:data:`~fourdface.io.smiles.SMILE_COLUMNS`) of role
        ``psych``.

    Raises
    ------
    CaptureFormatError
        If the table names a sequence the manifest does not hold, or one whose subject
        disagrees with the manifest.
    """
    path = Path(source)
    table = labels
    duchenne, validated = table["duchenne"], table["validated"]
    rows = []
    for i, (subject, sequence) in enumerate(zip(table["subject"], table["sequence"], strict=True)):
        try:
            seq = manifest.get("psych", sequence)
        except KeyError:
            raise CaptureFormatError(
                path, f"sequence {sequence!r} is not a psych sequence of the manifest", line=i + 2
            ) from None
        if seq.subject != subject:
            raise CaptureFormatError(
                path,
                f"sequence {sequence!r} has subject {subject!r}; the manifest says {seq.subject!r}",
                line=i + 2,
            )
        if validated_only and not validated.iloc[i]:
            continue
        rows.append(
            {
                "dataset": "psych",
                "sequence": sequence,
                "subject": subject,
                "smile": sequence,
                "start": 0,
                "stop": seq.n_frames,
                "duchenne": bool(duchenne.iloc[i]),
                "role": "psych",
                "validated": bool(validated.iloc[i]),
            }
        )
    return _frame(rows)


def _overlaps(start: int, end: int, spans: Iterable[tuple[int, int]]) -> bool:
    return any(s < end and start < e for s, e in spans)


def convo_smiles(eafs: Mapping[Path, EafAnnotations], manifest: Manifest) -> pd.DataFrame:
    """The conversation smiles of the ELAN files, with their roles (3.3.2).

    Parameters
    ----------
    eafs
        ELAN files named ``<conv>_<side>.eaf`` (the CCDb layout; the name says which
        convo sequence of the manifest each belongs to) -> their annotations
        (:func:`fourdface.io.elan.read_eaf`).
    manifest
        The data root's manifest (capture rate, sequences).

    Returns
    -------
    pandas.DataFrame
        Smile table rows of roles ``FC`` and ``BC``; smile ids ``<sequence>_s<NN>`` number
        the file's Smile annotations in time order. Frames are ``ms_to_frame`` of the
        annotation times, clipped to the sequence.

    Raises
    ------
    CaptureFormatError
        If a file lacks a Smile, Frontchannel or Backchannel tier, or matches no convo
        sequence of the manifest.
    """
    by_side = {(s.conversation, s.side): s for s in manifest.select("convo")}
    rows = []
    for path, eaf in eafs.items():
        path = Path(path)
        conv, _, side = path.stem.rpartition("_")
        seq = by_side.get((conv, side))
        if seq is None:
            raise CaptureFormatError(
                path, f"no convo sequence of conversation {conv!r}, side {side!r} in the manifest"
            )
        eaf.require_tiers(*EXPERIMENT_TIERS)
        fc = [(a.start_ms, a.end_ms) for a in eaf.annotations("Frontchannel")]
        bc = [(a.start_ms, a.end_ms) for a in eaf.annotations("Backchannel")]
        for n, ann in enumerate(eaf.annotations("Smile"), start=1):
            is_fc = _overlaps(ann.start_ms, ann.end_ms, fc)
            is_bc = _overlaps(ann.start_ms, ann.end_ms, bc)
            if is_fc == is_bc:
                logger.info(
                    "%s: smile %d-%d ms overlaps %s; it has no FC/BC role and is left out",
                    path,
                    ann.start_ms,
                    ann.end_ms,
                    "both a Frontchannel and a Backchannel" if is_fc else "neither tier",
                )
                continue
            start = int(np.clip(ms_to_frame(ann.start_ms, manifest.fps), 0, seq.n_frames - 1))
            stop = int(np.clip(ms_to_frame(ann.end_ms - 1, manifest.fps) + 1, 1, seq.n_frames))
            rows.append(
                {
                    "dataset": "convo",
                    "sequence": seq.sequence,
                    "subject": seq.subject,
                    "smile": f"{seq.sequence}_s{n:02d}",
                    "start": start,
                    "stop": stop,
                    "duchenne": None,
                    "role": "FC" if is_fc else "BC",
                    "validated": True,
                }
            )
    return _frame(rows)


def smile_table(
    manifest: Manifest,
    *,
    labels: pd.DataFrame | None = None,
    eafs: Mapping[Path, EafAnnotations] | None = None,
    validated_only: bool = True,
    labels_source: str | Path = "psych/labels.csv",
) -> pd.DataFrame:
    """The smile table of a data root: psych smiles from labels, convo smiles from ELAN.

    Parameters
    ----------
    manifest
        The data root's manifest.
    labels
        ``psych/labels.csv`` read (:func:`fourdface.io.labels.read_labels`), or ``None``
        for no psych rows.
    eafs
        The conversations' ELAN files and their annotations, as :func:`convo_smiles`
        takes them (None: no convo rows).
    validated_only
        Keep only validated psych smiles (config ``interactions.validated_only``).
    labels_source
        The labels file, named in errors.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`~fourdface.io.smiles.SMILE_COLUMNS`; psych rows first, each data
        set in input order.
    """
    parts = []
    if labels is not None:
        parts.append(
            psych_smiles(labels, manifest, validated_only=validated_only, source=labels_source)
        )
    parts.append(convo_smiles(eafs or {}, manifest))
    return _frame([row for part in parts for row in part.to_dict("records")])


def _frame(rows: list[dict]) -> pd.DataFrame:
    table = pd.DataFrame(rows, columns=list(SMILE_COLUMNS))
    table = table.astype({"start": np.int64, "stop": np.int64})
    table["duchenne"] = table["duchenne"].astype(object)
    return table


def interactions(smiles: pd.DataFrame, manifest: Manifest, *, window_s: float) -> pd.DataFrame:
    """Frontchannel smile -> backchannel smile interactions (6.5.2).

    Parameters
    ----------
    smiles
        A smile table (only its FC and BC rows are used).
    manifest
        Gives each convo sequence's conversation and side, and the capture rate.
    window_s
        A backchannel smile answers a frontchannel smile of the other side of the same
        conversation when it starts ``0 <= offset < window_s * fps`` frames after it
        (config ``interactions.window_s``, 2 s).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`~fourdface.io.smiles.INTERACTION_COLUMNS`, one row per (FC, BC)
        pair, in FC order; ``offset`` in frames. An FC smile answered by several BC
        smiles gives several rows.
    """
    window = window_s * manifest.fps
    convo = smiles[smiles["dataset"] == "convo"]
    where = {s.sequence: (s.conversation, s.side) for s in manifest.select("convo")}
    rows = []
    fcs = convo[convo["role"] == "FC"]
    bcs = convo[convo["role"] == "BC"]
    for fc in fcs.itertuples(index=False):
        conv, side = where[fc.sequence]
        for bc in bcs.itertuples(index=False):
            bc_conv, bc_side = where[bc.sequence]
            offset = int(bc.start) - int(fc.start)
            if bc_conv == conv and bc_side != side and 0 <= offset < window:
                rows.append(
                    {
                        "interaction": f"{fc.smile}__{bc.smile}",
                        "conversation": conv,
                        "fc_smile": fc.smile,
                        "fc_sequence": fc.sequence,
                        "fc_subject": fc.subject,
                        "bc_smile": bc.smile,
                        "bc_sequence": bc.sequence,
                        "bc_subject": bc.subject,
                        "offset": offset,
                    }
                )
    table = pd.DataFrame(rows, columns=list(INTERACTION_COLUMNS))
    return table.astype({"offset": np.int64})


def smile_frames(smiles: pd.DataFrame) -> set[int]:
    """The frames inside some smiles of one sequence (``start <= frame < stop`` of any
    row), each once where smiles overlap."""
    frames: set[int] = set()
    for start, stop in zip(smiles["start"].astype(int), smiles["stop"].astype(int), strict=True):
        frames.update(range(start, stop))
    return frames


def sequence_smiles(smiles: pd.DataFrame, dataset: str, sequence: str) -> pd.DataFrame:
    """The rows of a smile table of one sequence."""
    return smiles[(smiles["dataset"] == dataset) & (smiles["sequence"] == sequence)]


def interaction_smiles(smiles: pd.DataFrame, pairs: pd.DataFrame) -> pd.DataFrame:
    """The FC and BC smiles that take part in an interaction (the thesis's 22 + 22, 7.1)."""
    used = set(pairs["fc_smile"]) | set(pairs["bc_smile"])
    return smiles[(smiles["dataset"] == "convo") & smiles["smile"].isin(used)].reset_index(
        drop=True
    )
