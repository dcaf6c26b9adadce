"""Training and applying a material classifier on recorded material scans (§V-C)."""

import numpy as np
import pandas as pd
from joblib import Parallel, delayed
from sklearn.base import clone
from sklearn.metrics import confusion_matrix
from sklearn.model_selection import StratifiedKFold
from sklearn.pipeline import Pipeline
from sklearn.utils import Bunch

from pdm2learn.preprocessing import TimeWindow
from pdm2learn.workflow._choose import choose
from pdm2learn.workflow._scans import as_scan, check_same_rate, select

__all__ = ["predict_materials", "train_classifier"]


def train_classifier(scan, classifier="boss-ensemble", window=(50e-6, 180e-6),
                     cv=5, n_jobs=None, random_state=None, progress=None,
                     **params) -> Bunch:  # fmt: skip
    """Cross-validate and fit a classifier on the ``material`` shots of a scan.

    The classes are the shots' ``label`` (``ScanPlan.materials``). The model
    is a pipeline: the record's ``window`` (the first OA and US arrivals),
    then the classifier chosen by its plugin name. It is scored by stratified
    ``cv``-fold cross-validation, then fitted on every record.

    Parameters
    ----------
    scan : str, Path or Bunch
        A scan file, ``load_scan(path)`` or ``make_materials(...)``.
    classifier : str or estimator, default="boss-ensemble"
        A plugin name of the ``classifiers`` stage (``pdm2 plugins``), or an
        unfitted classifier (cloned).
    window : (float, float) or None, default=(50e-6, 180e-6)
        Part of each record kept, in s from the trigger; ``None`` keeps all
        (records already cut, as ``make_materials`` gives them).
    cv : int, default=5
        Cross-validation folds (each class needs at least ``cv`` records).
    n_jobs : int or None, default=None
        Folds fitted in parallel (joblib).
    random_state : int or None, default=None
        Seeds the folds, and the classifier when it is chosen by name.
    progress : callable or None, default=None
        Called as ``progress(done, total)`` after each fold and after the
        final fit (``total`` is ``cv + 1``).
    **params
        Parameters of the classifier.

    Returns
    -------
    result : Bunch
        ``model`` (fitted on all records), ``labels`` (the classes),
        ``predicted`` (each record's cross-validated prediction),
        ``accuracy`` (cross-validated), ``confusion`` (row-normalised,
        true class per row, in the order of ``labels``) and ``shots``.
    """
    scan = as_scan(scan)
    shots, waveforms = select(scan, ("material",), "A material classifier")
    y = shots["label"].astype(str).to_numpy()
    classes, counts = np.unique(y, return_counts=True)
    if "" in classes or classes.size < 2:
        raise ValueError(
            "A material classifier needs records of two or more labelled targets; "
            f"the scan's labels are {classes.tolist()}. Record them with "
            "pdm2 scan --plan materials --labels A,B,..."
        )
    if counts.min() < cv:
        raise ValueError(
            f"{cv}-fold cross-validation needs {cv} records per target; "
            f"{classes[counts.argmin()]!r} has {counts.min()}. Record more, or "
            "lower cv."
        )
    chosen = choose("classifiers", classifier, random_state=random_state, **params)
    steps = [("classifier", chosen)]
    if window is not None:
        steps.insert(0, ("window", TimeWindow(float(scan.fs), *window)))
    model = Pipeline(steps)
    folds = StratifiedKFold(cv, shuffle=True, random_state=random_state)
    tested, guesses = [], []
    # Fold by fold (rather than cross_val_predict) so progress can follow them.
    done = Parallel(n_jobs=n_jobs, return_as="generator")(
        delayed(_fold)(model, waveforms, y, train, test)
        for train, test in folds.split(waveforms, y)
    )
    for k, (test, guess) in enumerate(done, start=1):
        tested.append(test)
        guesses.append(guess)
        if progress is not None:
            progress(k, cv + 1)
    predicted = np.concatenate(guesses)[np.argsort(np.concatenate(tested))]
    model.fit(waveforms, y)
    if progress is not None:
        progress(cv + 1, cv + 1)
    return Bunch(
        model=model,
        labels=classes,
        predicted=predicted,
        accuracy=float(np.mean(predicted == y)),
        confusion=confusion_matrix(y, predicted, labels=classes, normalize="true"),
        shots=shots,
    )


def _fold(model, X, y, train, test):
    """One cross-validation fold: the test indices and their predictions."""
    return test, clone(model).fit(X[train], y[train]).predict(X[test])


def predict_materials(scan, model) -> pd.DataFrame:
    """Predict the target of every ``material`` shot of a scan.

    Parameters
    ----------
    scan : str, Path or Bunch
    model : Pipeline
        From :func:`train_classifier`.

    Returns
    -------
    shots : pandas.DataFrame
        The material shots with a ``predicted`` column.
    """
    scan = as_scan(scan)
    check_same_rate(scan, model, "classifier")
    shots, waveforms = select(scan, ("material",), "A material prediction")
    return shots.assign(predicted=pd.Series(model.predict(waveforms)))
