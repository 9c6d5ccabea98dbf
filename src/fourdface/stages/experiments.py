"""File-to-file entry points of ``workflow/rules/experiments.smk`` (thesis ch. 7; each rule
script calls one).

Every function reads its inputs from paths, calls :mod:`fourdface.experiments` (which
takes and returns tables), and writes tidy CSV (and PNG) outputs, so the workflow's
scripts stay one call and each stage can be run and tested without Snakemake.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path

import pandas as pd

from fourdface.experiments.classify import svm_params
from fourdface.experiments.exp1 import experiment1 as classify_smiles
from fourdface.experiments.exp2 import amplitude_measures, summarise_levels
from fourdface.experiments.exp3 import (
    build_coupled_model,
    build_one_sided_model,
    exp1_combined_confusion,
)
from fourdface.experiments.exp3 import experiment3 as classify_predictions
from fourdface.experiments.exp4 import curve_figure_data, plot_curves, predicted_vs_original
from fourdface.experiments.params import Exp1Params, Exp2Params, Exp3Params, Exp4Params
from fourdface.experiments.smiles import interaction_smiles
from fourdface.experiments.smiles import interactions as find_interactions
from fourdface.experiments.smiles import smile_table as build_smile_table
from fourdface.experiments.study import stimulus_design
from fourdface.experiments.tables import table7_1 as sequence_details
from fourdface.io.bvectors import read_bvectors
from fourdface.io.confusion import read_confusion, write_confusion
from fourdface.io.elan import read_eaf
from fourdface.io.figures import save_figure
from fourdface.io.labels import read_labels
from fourdface.io.manifest import read_manifest
from fourdface.io.smiles import (
    read_interactions,
    read_smile_table,
    write_interactions,
    write_smile_table,
)
from fourdface.io.study import write_study_design
from fourdface.io.tables import write_table
from fourdface.model.coupled import IMPUTATIONS

logger = logging.getLogger(__name__)

PathLike = str | Path


def smile_table(
    dataset: str,
    manifest: PathLike,
    annotations: Sequence[PathLike],
    output: PathLike,
    *,
    validated_only: bool = True,
) -> pd.DataFrame:
    """Write one data set's smile table (``work/<preset>/model/<dataset>/smiles.csv``).

    ``annotations``: ``[psych/labels.csv]`` for psych, the ELAN files for convo.
    """
    m = read_manifest(manifest)
    if dataset == "psych":
        (labels,) = annotations
        table = build_smile_table(
            m, labels=read_labels(labels), validated_only=validated_only, labels_source=labels
        )
    else:
        table = build_smile_table(m, eafs={Path(p): read_eaf(p) for p in annotations})
    write_smile_table(output, table)
    logger.info("%s: %d smiles", dataset, len(table))
    return table


def interactions(
    manifest: PathLike, smiles: PathLike, output: PathLike, *, window_s: float
) -> pd.DataFrame:
    """Write the FC -> BC interactions of the convo smile table (6.5.2)."""
    pairs = find_interactions(read_smile_table(smiles), read_manifest(manifest), window_s=window_s)
    write_interactions(output, pairs)
    logger.info("%d interactions within %.2f s", len(pairs), window_s)
    return pairs


def _convo_smiles(smiles: PathLike, pairs: PathLike) -> tuple[pd.DataFrame, pd.DataFrame]:
    table = read_smile_table(smiles)
    interaction_table = read_interactions(pairs)
    return interaction_smiles(table, interaction_table), interaction_table


def table7_1(
    manifest: PathLike,
    psych_smiles: PathLike | None,
    convo_smiles: PathLike | None,
    pairs: PathLike | None,
    output: PathLike,
) -> pd.DataFrame:
    """Write Table 7.1 (sequence details), with the rows of the data sets given (a data
    root may have only posed smiles, or only conversations with ``pairs``)."""
    psych = None if psych_smiles is None else read_smile_table(psych_smiles)
    convo = None if convo_smiles is None else _convo_smiles(convo_smiles, pairs)[0]
    table = sequence_details(psych, convo, read_manifest(manifest).fps)
    write_table(output, table)
    return table


def experiment1(
    smiles: Mapping[str, PathLike],
    pairs: PathLike | None,
    bvectors: Mapping[str, Sequence[PathLike]],
    grid: Exp1Params,
    classification: PathLike,
    confusion: PathLike,
    *,
    n_jobs: int = 1,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write experiment 1's classification and confusion tables, with the rows of the
    data sets of ``smiles`` (``psych`` before ``convo``; a data root may have only one).

    ``smiles``: data set -> its smile table; ``pairs``: the interactions (needed with
    ``convo``, whose smiles are those that form one). ``bvectors``: data set -> its
    ``bvectors_without_<subject>.csv`` files (the subject is read from the file name).
    ``n_jobs``: test subjects classified in parallel.
    """
    by_dataset = {}
    for dataset in ("psych", "convo"):
        if dataset not in smiles:
            continue
        if dataset == "psych":
            by_dataset["psych"] = read_smile_table(smiles["psych"])
        elif pairs is None:
            raise ValueError("experiment 1 on conversations needs their interactions")
        else:
            by_dataset["convo"] = _convo_smiles(smiles["convo"], pairs)[0]
    if not by_dataset:
        raise ValueError("experiment 1 needs the smiles of psych or convo")
    bvector_tables = {
        d: {Path(p).stem.removeprefix("bvectors_without_"): read_bvectors(p) for p in paths}
        for d, paths in bvectors.items()
    }
    table, counts = classify_smiles(
        by_dataset, bvector_tables, grid, selection=grid.selection, n_jobs=n_jobs
    )
    write_table(classification, table)
    write_confusion(confusion, counts)
    return table, counts


def experiment3(
    convo_smiles: PathLike,
    pairs: PathLike,
    bvectors_all: PathLike,
    exp1_confusion: PathLike,
    exp3: Exp3Params,
    grid: Exp1Params,
    output: PathLike,
) -> pd.DataFrame:
    """Write Table 7.15 (predicted FC/BC classification) beside Table 7.16 (7.7).

    The configured imputation (``exp3.imputation``) comes first; the other strategy
    follows, labelled in the ``imputation`` column.
    """
    convo, interaction_table = _convo_smiles(convo_smiles, pairs)
    model = build_coupled_model(
        convo,
        interaction_table,
        read_bvectors(bvectors_all),
        degree=exp3.degree,
        n_pcs=exp3.n_pcs,
        source=str(bvectors_all),
    )
    order = [exp3.imputation, *(i for i in IMPUTATIONS if i != exp3.imputation)]
    predicted = classify_predictions(model, svm_params(grid), k=exp3.k, imputations=order)
    original = exp1_combined_confusion(read_confusion(exp1_confusion))
    table = pd.concat([predicted, original], ignore_index=True)
    write_table(output, table)
    return table


def experiment4(
    psych_smiles: PathLike,
    convo_smiles: PathLike,
    pairs: PathLike,
    psych_bvectors: PathLike,
    convo_bvectors: PathLike,
    exp4: Exp4Params,
    similarity: PathLike,
    curves_csv: PathLike,
    curves_png: PathLike,
) -> pd.DataFrame:
    """Write experiment 4's predicted-vs-original measures and Figures 7.11-7.14's data.

    Psych: a one-sided model of the validated smiles (degree ``exp4.psych_degree``);
    convo: the coupled model (degree ``exp4.convo_degree``), backchannels predicted from
    frontchannels. The figure shows the first interaction's FC (predicted FC given BC)
    and BC (BC given FC), PCs 1 and 3.
    """
    psych = read_smile_table(psych_smiles)
    psych_bv = read_bvectors(psych_bvectors)
    one_sided = build_one_sided_model(
        psych,
        psych_bv,
        degree=exp4.psych_degree,
        n_pcs=exp4.n_pcs,
        source=str(psych_bvectors),
    )
    k, imputation = exp4.k, exp4.imputation
    psych_table, _ = predicted_vs_original(
        one_sided, "psych", psych, k=k, imputation=imputation, dataset="psych"
    )
    convo, interaction_table = _convo_smiles(convo_smiles, pairs)
    convo_bv = read_bvectors(convo_bvectors)
    coupled = build_coupled_model(
        convo,
        interaction_table,
        convo_bv,
        degree=exp4.convo_degree,
        n_pcs=exp4.n_pcs,
        source=str(convo_bvectors),
    )
    tables, curves = [psych_table], []
    for side in ("FC", "BC"):
        table, predicted = predicted_vs_original(coupled, side, convo, k=k, imputation=imputation)
        tables.append(table)
        curves.append(curve_figure_data(coupled, side, predicted, convo, convo_bv, 0))
    out = pd.concat(tables, ignore_index=True)
    write_table(similarity, out)
    data = pd.concat(curves, ignore_index=True)
    pcs = tuple(p for p in (1, 3) if p <= exp4.n_pcs) or (1,)
    save_figure(plot_curves(data, pcs=pcs), curves_png, data, curves_csv, dpi=100)
    return out


def experiment2(
    psych_smiles: PathLike,
    convo_smiles: PathLike,
    pairs: PathLike,
    psych_bvectors: PathLike,
    convo_bvectors: PathLike,
    exp2: Exp2Params,
    measures: PathLike,
    summary: PathLike,
) -> pd.DataFrame:
    """Write experiment 2's objective measures per smile and level, and their summary.

    Psych: every validated smile; convo: the backchannel of every interaction (7.5).
    """
    convo, interaction_table = _convo_smiles(convo_smiles, pairs)
    backchannels = convo[convo["smile"].isin(interaction_table["bc_smile"])]
    parts = [
        amplitude_measures(
            table,
            read_bvectors(path),
            degree=exp2.degree,
            n_pcs=exp2.n_pcs,
            amplitudes=list(exp2.amplitudes),
        )
        for table, path in (
            (read_smile_table(psych_smiles), psych_bvectors),
            (backchannels, convo_bvectors),
        )
    ]
    out = pd.concat(parts, ignore_index=True)
    write_table(measures, out)
    write_table(summary, summarise_levels(out))
    return out


def study_design(
    psych_smiles: PathLike,
    convo_smiles: PathLike,
    pairs: PathLike,
    exp2: Exp2Params,
    seed: int,
    output: PathLike,
) -> pd.DataFrame:
    """Write the stimulus manifest of the perceptual studies (experiments 2 and 4, 7.4).

    Psych: the validated smiles over 4 groups, balanced by subject and smile type (D/ND);
    convo: the interactions (their backchannels) over 2 groups, balanced by subject.
    """
    psych = read_smile_table(psych_smiles)
    psych_units = pd.DataFrame(
        {
            "smile": psych["smile"],
            "subject": psych["subject"],
            "smile_type": psych["duchenne"].map({True: "D", False: "ND"}),
        }
    )
    interaction_table = read_interactions(pairs)
    convo_units = pd.DataFrame(
        {
            "smile": interaction_table["bc_smile"],
            "subject": interaction_table["bc_subject"],
            "smile_type": "BC",
        }
    )
    levels = list(exp2.amplitudes)
    design = pd.concat(
        [
            stimulus_design(psych_units, dataset="psych", n_groups=4, amplitudes=levels, seed=seed),
            stimulus_design(
                convo_units, dataset="convo", n_groups=2, amplitudes=levels, seed=seed + 1
            ),
        ],
        ignore_index=True,
    )
    write_study_design(output, design)
    return design
