"""Every experiment stage from files to tables on a small hand-made data root: shapes and
invariants (AUC in [0, 1], confusion counts sum to the test sequences, FC/BC balance)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from fourdface.experiments.params import Exp1Params, Exp2Params, Exp3Params, Exp4Params
from fourdface.io.bvectors import write_bvectors
from fourdface.io.elan import CCDB_TIERS, frame_to_ms, write_eaf
from fourdface.io.manifest import Manifest, Sequence, write_manifest
from fourdface.stages import experiments as stage

FPS, N = 10, 200
SUBJECTS = ["A", "B", "C", "D"]
CONVERSATIONS = {"AB_1": ("A", "B"), "CD_1": ("C", "D")}
# per side: its FC smile starts; the other side answers each 5-12 frames later
FC_STARTS = {"C1": [10, 50], "C2": [110, 150]}
GRID = Exp1Params(
    degrees=(3,), n_pcs=(2,), use_mu=(True,), use_frames=(True, False), nu=(0.3, 0.5), gamma=(0.1,)
)
EXP3 = Exp3Params(degree=3, n_pcs=2, k=15, imputation="pc_by_pc")
EXP2 = Exp2Params(degree=14, n_pcs=2, amplitudes=(30, 70, 100, 130, 170))
EXP4 = Exp4Params(psych_degree=3, convo_degree=3, n_pcs=2, k=15, imputation="pc_by_pc")


def _ms(frame: int) -> int:
    return int(frame_to_ms(frame, FPS))


def _bump(n: int) -> np.ndarray:
    return np.sin(np.linspace(0, np.pi, n))


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    rng = np.random.default_rng(0)
    base = tmp_path_factory.mktemp("root")
    seqs, labels, curves = [], [], {}
    for s in SUBJECTS:
        for i, duchenne in enumerate([True, False, True]):
            name = f"{s}_{'D' if duchenne else 'ND'}_{i}"
            n = int(rng.integers(40, 60))
            seqs.append(Sequence("psych", name, s, n, f"psych/{name}"))
            labels.append([s, name, duchenne, True])
            b = _bump(n)
            curves[("psych", name)] = np.stack([2 * b, (1.5 if duchenne else 0.5) * b**2], 1)
    for conv, subjects in CONVERSATIONS.items():
        tiers = {"C1": {}, "C2": {}}
        sides = {"C1": np.zeros((N, 2)), "C2": np.zeros((N, 2))}
        for side, other in (("C1", "C2"), ("C2", "C1")):
            turn = (0, 100) if side == "C1" else (100, 200)
            tiers[side]["Frontchannel"] = [(_ms(turn[0]), _ms(turn[1]), "speaker")]
            for start in FC_STARTS[side]:
                n_fc, n_bc, off = 30, int(rng.integers(12, 20)), int(rng.integers(5, 12))
                amp = rng.uniform(0.8, 1.6)
                sides[side][start : start + n_fc] += np.stack(
                    [amp * _bump(n_fc), np.sin(np.linspace(0, 6 * np.pi, n_fc))], 1
                )
                bc = start + off
                sides[other][bc : bc + n_bc] += np.stack([amp * _bump(n_bc), 0 * _bump(n_bc)], 1)
                tiers[side].setdefault("Smile", []).append((_ms(start), _ms(start + n_fc), ""))
                tiers[other].setdefault("Smile", []).append((_ms(bc), _ms(bc + n_bc), ""))
                tiers[other].setdefault("Backchannel", []).append(
                    (_ms(bc), _ms(bc + n_bc), "smile")
                )
        for k, side in enumerate(("C1", "C2")):
            name = f"{conv}_{side}"
            seqs.append(
                Sequence("convo", name, subjects[k], N, f"convo/{conv}/{name}", 0, conv, side)
            )
            (base / "convo" / conv).mkdir(parents=True, exist_ok=True)
            write_eaf(base / "convo" / conv / f"{name}.eaf", tiers[side], tiers=CCDB_TIERS)
            curves[("convo", name)] = sides[side]
    write_manifest(Manifest(fps=FPS, subjects=SUBJECTS, sequences=seqs), base)
    (base / "psych").mkdir()
    pd.DataFrame(labels, columns=["subject", "sequence", "duchenne", "validated"]).to_csv(
        base / "psych" / "labels.csv", index=False
    )
    work = base / "work"
    for dataset in ("psych", "convo"):
        noisy = {
            key: (np.arange(len(c)), c + 0.03 * rng.normal(size=c.shape))
            for key, c in curves.items()
            if key[0] == dataset
        }
        write_bvectors(work / dataset / "bvectors_all.csv", noisy)
        for s in SUBJECTS:
            write_bvectors(work / dataset / f"bvectors_without_{s}.csv", noisy)
    return base


def test_every_stage_writes_consistent_tables(root) -> None:
    work, res, manifest = root / "work", root / "results", root / "manifest.yaml"
    psych = stage.smile_table("psych", manifest, [root / "psych" / "labels.csv"], work / "p.csv")
    convo = stage.smile_table(
        "convo", manifest, sorted((root / "convo").glob("*/*.eaf")), work / "c.csv"
    )
    assert len(psych) == 12 and len(convo) == 16
    pairs = stage.interactions(manifest, work / "c.csv", work / "i.csv", window_s=2.0)
    assert len(pairs) == 8 and pairs["offset"].between(5, 11).all()

    t71 = stage.table7_1(manifest, work / "p.csv", work / "c.csv", work / "i.csv", res / "t.csv")
    assert t71["n_sequences"].tolist() == [8, 8, 12]
    assert t71.loc[0, "mean_s"] == pytest.approx(3.0)

    bv = {d: sorted((work / d).glob("bvectors_without_*.csv")) for d in ("psych", "convo")}
    smiles = {"psych": work / "p.csv", "convo": work / "c.csv"}
    table, confusion = stage.experiment1(
        smiles, work / "i.csv", bv, GRID, res / "e1.csv", res / "c1.csv"
    )
    per_subject = table[table["subject"] != "mean"]
    assert len(per_subject) == 8 and (table["subject"] == "mean").sum() == 2
    assert per_subject["auc"].dropna().between(0, 1).all()
    sums = confusion.groupby(["dataset", "subject"])["count"].sum().to_dict()
    assert sums == {(r.dataset, r.subject): r.n_sequences for r in per_subject.itertuples()}
    assert table.loc[table["subject"] == "mean", "auc"].min() > 0.8  # planted differences
    assert pd.read_csv(res / "e1.csv").shape == table.shape
    # a data root with one data set: its rows alone, as in the table of both
    for dataset in ("psych", "convo"):
        alone, _ = stage.experiment1(
            {dataset: smiles[dataset]},
            work / "i.csv" if dataset == "convo" else None,
            {dataset: bv[dataset]},
            GRID,
            res / f"e1_{dataset}.csv",
            res / f"c1_{dataset}.csv",
        )
        full_rows = (res / "e1.csv").read_text().splitlines()
        rows = (res / f"e1_{dataset}.csv").read_text().splitlines()
        assert rows[0] == full_rows[0] and set(alone["dataset"]) == {dataset}
        assert rows[1:] == [r for r in full_rows[1:] if r.startswith(f"{dataset},")]

    exp3 = stage.experiment3(
        work / "c.csv",
        work / "i.csv",
        work / "convo" / "bvectors_all.csv",
        res / "c1.csv",
        EXP3,
        GRID,
        res / "e3.csv",
    )
    assert exp3["imputation"].iloc[0] == "pc_by_pc"
    for (_, _), rows in exp3.groupby(["table", "imputation"]):
        assert rows["count"].sum() == 16
        assert rows.groupby("actual")["count"].sum().tolist() == [8, 8]  # BC, FC: 8/8
        assert rows["accuracy"].between(0, 1).all()

    sim = stage.experiment4(
        work / "p.csv",
        work / "c.csv",
        work / "i.csv",
        work / "psych" / "bvectors_all.csv",
        work / "convo" / "bvectors_all.csv",
        EXP4,
        res / "e4.csv",
        res / "f.csv",
        res / "f.png",
    )
    assert sim.groupby("role").size().to_dict() == {"BC": 16, "FC": 16, "psych": 24}
    assert sim["curve_correlation"].dropna().between(-1, 1).all()
    assert (res / "f.png").stat().st_size > 1000

    measures = stage.experiment2(
        work / "p.csv",
        work / "c.csv",
        work / "i.csv",
        work / "psych" / "bvectors_all.csv",
        work / "convo" / "bvectors_all.csv",
        EXP2,
        res / "e2.csv",
        res / "e2s.csv",
    )
    assert len(measures) == (12 + 8) * 5
    summary = pd.read_csv(res / "e2s.csv").set_index(["dataset", "level"])
    for dataset in ("psych", "convo"):
        dev = summary.loc[dataset, "rms_from_original_sd"]
        assert dev.loc[100] == pytest.approx(0, abs=1e-9)
        assert dev.loc[30] > dev.loc[70] > 0 and dev.loc[170] > dev.loc[130] > 0
        radius = summary.loc[dataset, "max_radius_ratio"]
        assert radius.loc[170] > radius.loc[100] > radius.loc[30]
    # short BC smiles get the highest degree their frames determine
    assert (measures["degree"] == np.minimum(14, measures["n_frames"] - 1)).all()
    assert measures["degree"].min() < 14

    design = stage.study_design(
        work / "p.csv", work / "c.csv", work / "i.csv", EXP2, 0, res / "d.csv"
    )
    assert design.groupby("dataset")["group"].nunique().to_dict() == {"convo": 2, "psych": 4}
    assert len(design) == (12 + 8) * 7
