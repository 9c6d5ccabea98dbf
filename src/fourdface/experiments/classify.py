"""nu-SVM classification of smile sequences, leave one subject out (7.3).

A nu-SVM with a Gaussian RBF kernel (scikit-learn :class:`~sklearn.svm.NuSVC`, libSVM
inside, as the thesis used) on standardised features (the scaler is fitted on the
training fold only, as the libSVM guide the thesis cites recommends); the score of a test
set is the AUC of the decision values (7.3) beside the raw accuracy. ``nu`` must satisfy
``nu <= 2 min(n+, n-) / n`` on each training fold; a larger grid value is lowered to that
bound for the fold (libSVM's cost parameter has no effect on a nu-SVM, so the thesis's
constant "SVM Cost" column has no counterpart).

Grid selection: ``"nested"`` chooses the grid point by an inner leave-one-subject-out
over the training subjects only (pooled inner decision values -> AUC), so the test
subject is never seen; ``"per_subject"`` is the thesis's choice of the best grid point for
each test subject by its own test AUC, which is optimistic and labelled so.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt
import sklearn
from scipy.stats import rankdata
from sklearn.svm import NuSVC

from fourdface.experiments.params import SELECTIONS, Exp1Params


@dataclass(frozen=True)
class FeatureKey:
    """The feature half of a grid point: what goes into the feature vectors."""

    degree: int
    n_pcs: int
    use_mu: bool
    use_frames: bool


@dataclass(frozen=True)
class GridPoint:
    """One point of the experiment-1 grid (7.3)."""

    degree: int
    n_pcs: int
    use_mu: bool
    use_frames: bool
    nu: float
    gamma: float

    @property
    def features(self) -> FeatureKey:
        return FeatureKey(self.degree, self.n_pcs, self.use_mu, self.use_frames)

    def as_dict(self) -> dict:
        return asdict(self)


def feature_keys(grid: Exp1Params) -> list[FeatureKey]:
    """Every feature combination of a grid, simplest first."""
    return [
        FeatureKey(d, p, m, f)
        for d, p, m, f in itertools.product(grid.degrees, grid.n_pcs, grid.use_mu, grid.use_frames)
    ]


def svm_params(grid: Exp1Params) -> list[tuple[float, float]]:
    """Every ``(nu, gamma)`` of a grid."""
    return list(itertools.product(grid.nu, grid.gamma))


def max_feasible_nu(y: npt.ArrayLike) -> float:
    """The largest feasible nu of a training set: ``2 min(n+, n-) / n``."""
    y = np.asarray(y).astype(bool)
    return 2.0 * min(y.sum(), (~y).sum()) / y.size


def feasible_nu(nu: float, y: npt.ArrayLike) -> float:
    """``nu`` lowered to the training set's feasibility bound where it exceeds it."""
    bound = max_feasible_nu(y) * (1.0 - 1e-9)
    return float(min(nu, bound))


def fit_decision(
    X_train: npt.ArrayLike,
    y_train: npt.ArrayLike,
    X_test: npt.ArrayLike,
    nu: float,
    gamma: float,
) -> npt.NDArray[np.float64]:
    """Train a nu-SVM (RBF) and return its decision values on the test set.

    Parameters
    ----------
    X_train, X_test
        ``(n, n_features)`` feature vectors; standardised by the training set's mean and
        standard deviation.
    y_train
        ``(n,)`` booleans, ``True`` = the positive class (Duchenne, frontchannel).
    nu, gamma
        SVM parameters; ``nu`` is made feasible (:func:`feasible_nu`).

    Returns
    -------
    numpy.ndarray
        ``(n_test,)`` decision values, positive = predicted positive class; all NaN if the
        training set lacks a class.
    """
    X_train, X_test = np.asarray(X_train, float), np.asarray(X_test, float)
    y_train = np.asarray(y_train).astype(bool)
    if y_train.all() or not y_train.any():
        return np.full(X_test.shape[0], np.nan)
    mean = X_train.mean(axis=0)
    scale = X_train.std(axis=0)
    scale[scale == 0] = 1.0  # a constant feature stays zero, as StandardScaler leaves it
    svm = NuSVC(nu=feasible_nu(nu, y_train), kernel="rbf", gamma=gamma)
    # The arrays are finite and the parameters valid by construction; skipping
    # scikit-learn's re-checks halves the cost of these small fits, of which a nested
    # selection makes tens of thousands.
    with sklearn.config_context(assume_finite=True, skip_parameter_validation=True):
        svm.fit((X_train - mean) / scale, y_train)
        decision = svm.decision_function((X_test - mean) / scale)
    return decision if svm.classes_[1] else -decision


def auc_score(y: npt.ArrayLike, decision: npt.ArrayLike) -> float:
    """AUC of decision values (NaN when ``y`` has one class or a decision is NaN).

    The area under the ROC curve is the Mann-Whitney statistic of the positives'
    decision values over the negatives', ``U / (n+ n-)``, ties counting one half:
    ``U = R+ - n+ (n+ + 1) / 2`` with ``R+`` the positives' sum of (mid-)ranks. Equal to
    :func:`sklearn.metrics.roc_auc_score`, at a twentieth of its cost, which matters
    where a nested selection scores thousands of grid points.
    """
    y, decision = np.asarray(y).astype(bool), np.asarray(decision, float)
    if y.all() or not y.any() or np.isnan(decision).any():
        return float("nan")
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    u = rankdata(decision)[y].sum() - n_pos * (n_pos + 1) / 2.0
    return float(u / (n_pos * n_neg))


def accuracy(y: npt.ArrayLike, decision: npt.ArrayLike) -> float:
    """Share of correct predictions, predicted positive where ``decision > 0``."""
    y, decision = np.asarray(y).astype(bool), np.asarray(decision, float)
    return float(np.mean((decision > 0) == y))


def loso_decisions(
    X: npt.ArrayLike,
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    nu: float,
    gamma: float,
) -> npt.NDArray[np.float64]:
    """Leave-one-group-out decision values: each row scored by a model without its group."""
    X, y, groups = np.asarray(X, float), np.asarray(y).astype(bool), np.asarray(groups)
    out = np.full(y.size, np.nan)
    for g in np.unique(groups):
        test = groups == g
        out[test] = fit_decision(X[~test], y[~test], X[test], nu, gamma)
    return out


def _score(y: np.ndarray, decision: np.ndarray) -> tuple[float, float]:
    """(AUC, accuracy) with NaN AUC ranked lowest; for choosing between grid points."""
    auc = auc_score(y, decision)
    acc = accuracy(y, decision) if not np.isnan(decision).any() else -1.0
    return (-1.0 if np.isnan(auc) else auc), acc


def select_nested(
    features: Mapping[FeatureKey, npt.ArrayLike],
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    params: Iterable[tuple[float, float]],
) -> tuple[GridPoint, float]:
    """Choose a grid point by leave-one-subject-out over the given (training) rows.

    Parameters
    ----------
    features
        Feature key -> ``(n, n_features)`` feature vectors of the training smiles only.
    y, groups
        ``(n,)`` labels and subjects of those smiles.
    params
        ``(nu, gamma)`` pairs.

    Returns
    -------
    tuple
        The best grid point (highest pooled inner AUC, then accuracy, then grid order)
        and its inner AUC (NaN if no point gave one).
    """
    y, groups = np.asarray(y).astype(bool), np.asarray(groups)
    params = list(params)
    best, best_score = None, None
    for key, X in features.items():
        for nu, gamma in params:
            score = _score(y, loso_decisions(X, y, groups, nu, gamma))
            if best_score is None or score > best_score:
                best, best_score = GridPoint(**asdict(key), nu=nu, gamma=gamma), score
    if best is None:
        raise ValueError("the grid is empty")
    return best, (float("nan") if best_score[0] < 0 else best_score[0])


def select_per_subject(
    features: Mapping[FeatureKey, npt.ArrayLike],
    y: npt.ArrayLike,
    train: npt.ArrayLike,
    params: Iterable[tuple[float, float]],
) -> tuple[GridPoint, float]:
    """The thesis's selection: the grid point that scores best on the test rows themselves.

    Optimistic by construction (the test subject chooses its own parameters).
    ``train`` is the boolean mask of training rows; the others are the test subject's.
    """
    y, train = np.asarray(y).astype(bool), np.asarray(train).astype(bool)
    params = list(params)
    best, best_score = None, None
    for key, X in features.items():
        X = np.asarray(X, float)
        for nu, gamma in params:
            decision = fit_decision(X[train], y[train], X[~train], nu, gamma)
            score = _score(y[~train], decision)
            if best_score is None or score > best_score:
                best, best_score = GridPoint(**asdict(key), nu=nu, gamma=gamma), score
    if best is None:
        raise ValueError("the grid is empty")
    return best, (float("nan") if best_score[0] < 0 else best_score[0])


@dataclass(frozen=True)
class SubjectResult:
    """The outcome for one test subject."""

    subject: str
    point: GridPoint
    selection_auc: float
    nu_used: float
    decision: npt.NDArray[np.float64]
    y: npt.NDArray[np.bool_]

    @property
    def auc(self) -> float:
        return auc_score(self.y, self.decision)

    @property
    def accuracy(self) -> float:
        return accuracy(self.y, self.decision)


def classify_subject(
    features: Mapping[FeatureKey, npt.ArrayLike],
    y: npt.ArrayLike,
    groups: npt.ArrayLike,
    subject: str,
    params: Sequence[tuple[float, float]],
    *,
    selection: str = "nested",
) -> SubjectResult:
    """Select a grid point, train on the other subjects, score ``subject``'s smiles.

    Parameters
    ----------
    features
        Feature key -> ``(n, n_features)`` feature vectors of every smile (those of the
        test subject computed with the model built without it).
    y, groups
        ``(n,)`` labels (``True`` = positive class) and subjects.
    subject
        The test subject.
    params
        ``(nu, gamma)`` pairs.
    selection
        ``"nested"`` or ``"per_subject"`` (optimistic).
    """
    if selection not in SELECTIONS:
        raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {selection!r}")
    y, groups = np.asarray(y).astype(bool), np.asarray(groups)
    train = groups != subject
    if train.all():
        raise ValueError(f"subject {subject!r} has no smiles")
    if selection == "nested":
        inner = {k: np.asarray(X, float)[train] for k, X in features.items()}
        point, score = select_nested(inner, y[train], groups[train], params)
    else:
        point, score = select_per_subject(features, y, train, params)
    X = np.asarray(features[point.features], float)
    decision = fit_decision(X[train], y[train], X[~train], point.nu, point.gamma)
    return SubjectResult(
        subject=subject,
        point=point,
        selection_auc=score,
        nu_used=feasible_nu(point.nu, y[train]),
        decision=decision,
        y=y[~train],
    )


def confusion_counts(y: npt.ArrayLike, decision: npt.ArrayLike) -> dict[tuple[bool, bool], int]:
    """``(actual, predicted) -> count`` for the four combinations (predicted: decision > 0)."""
    y, pred = np.asarray(y).astype(bool), np.asarray(decision, float) > 0
    return {
        (a, p): int(np.sum((y == a) & (pred == p))) for a in (True, False) for p in (True, False)
    }
