"""The paper's material/structure experiment (§V-C): repeated 3:1 splits."""

import numpy as np
from sklearn.base import clone
from sklearn.metrics import ConfusionMatrixDisplay, confusion_matrix
from sklearn.model_selection import StratifiedShuffleSplit
from sklearn.utils import Bunch
from sklearn.utils.parallel import Parallel, delayed

from pdm2learn.classification import BOSSEnsemble

__all__ = ["material_experiment", "plot_material_confusion"]


def _trial(classifier, X, y, train, test, labels):
    fitted = clone(classifier).fit(X[train], y[train])
    predicted = fitted.predict(X[test])
    matrix = confusion_matrix(y[test], predicted, labels=labels, normalize="true")
    return matrix, float(np.mean(predicted == y[test]))


def material_experiment(
    X,
    y,
    n_trials=50,
    test_size=0.25,
    classifier=None,
    n_jobs=None,
    random_state=None,
    progress=None,
) -> Bunch:
    """Repeated random 3:1 train/test splits, averaged confusion matrix.

    As in the paper: the records are split at random into training and test
    sets (3:1, stratified by class, no overlap), a BOSS classifier is trained
    and tested, and this is repeated ``n_trials`` times.

    Parameters
    ----------
    X : array-like of shape (n_records, n_timepoints) or (n_records, 1, n_t)
        Waveforms (e.g. ``make_materials(...).waveforms``).
    y : array-like of shape (n_records,)
        Target labels.
    n_trials : int, default=50
        Random splits.
    test_size : float, default=0.25
        Fraction of the records tested in each split.
    classifier : estimator or None, default=None
        Cloned and fitted in each trial; ``None`` is
        ``BOSSEnsemble(random_state=random_state)``.
    n_jobs : int or None, default=None
        Trials run in parallel (joblib; ``None`` means 1).
    random_state : int or None, default=None
        Seeds the splits (and the default classifier).
    progress : callable or None, default=None
        Called as ``progress(done, n_trials)`` as each trial ends.

    Returns
    -------
    result : Bunch
        ``confusion`` (n_classes, n_classes), row-normalised (true class per
        row) and averaged over the trials; ``labels``; ``accuracies``
        (n_trials,); ``accuracy`` (mean) and ``accuracy_std`` (standard
        deviation over trials).
    """
    X, y = np.asarray(X), np.asarray(y)
    if X.shape[0] != y.shape[0]:
        raise ValueError(f"X has {X.shape[0]} records but y has {y.shape[0]} labels.")
    if int(n_trials) != n_trials or n_trials < 1:
        raise ValueError(f"n_trials must be a positive integer, got {n_trials!r}.")
    labels = np.unique(y)
    if classifier is None:
        classifier = BOSSEnsemble(random_state=random_state)
    splits = StratifiedShuffleSplit(
        n_splits=int(n_trials), test_size=test_size, random_state=random_state
    ).split(np.zeros(y.size), y)
    trials = Parallel(n_jobs=n_jobs, return_as="generator")(
        delayed(_trial)(classifier, X, y, train, test, labels) for train, test in splits
    )
    results = []
    for result in trials:
        results.append(result)
        if progress is not None:
            progress(len(results), int(n_trials))
    matrices, accuracies = zip(*results, strict=True)
    accuracies = np.array(accuracies)
    return Bunch(
        confusion=np.mean(matrices, axis=0),
        labels=labels,
        accuracies=accuracies,
        accuracy=float(accuracies.mean()),
        accuracy_std=float(accuracies.std()),
    )


def plot_material_confusion(result, title=None, ax=None) -> ConfusionMatrixDisplay:
    """Plot the averaged confusion matrix (the paper's Fig. 11 style).

    Parameters
    ----------
    result : Bunch
        Output of :func:`material_experiment`.
    title : str or None, default=None
    ax : matplotlib Axes or None, default=None

    Returns
    -------
    display : sklearn.metrics.ConfusionMatrixDisplay
    """
    display = ConfusionMatrixDisplay(result.confusion, display_labels=result.labels)
    display.plot(ax=ax, values_format=".2f", xticks_rotation=45, colorbar=False)
    display.ax_.set_title(
        title
        or f"accuracy {result.accuracy:.3f} ± {result.accuracy_std:.3f} "
        f"({result.accuracies.size} trials)"
    )
    return display
