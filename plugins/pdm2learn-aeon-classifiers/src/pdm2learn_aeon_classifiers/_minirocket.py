"""MiniRocket: random dilated convolutions and a ridge classifier."""

import numpy as np
from aeon.classification.convolution_based import MiniRocketClassifier as _MiniRocket

from pdm2learn_aeon_classifiers._adapter import BaseAeonClassifier, check_positive_int

__all__ = ["MiniRocketClassifier"]

# MiniRocket's kernels span 9 samples at dilation 1.
KERNEL_LENGTH = 9


class MiniRocketClassifier(BaseAeonClassifier):
    """MiniRocket (Dempster, Schmidt and Webb, KDD 2021), run by aeon.

    Each waveform is convolved with a fixed set of 84 length-9 kernels of two
    weight values at dilations spread up to the series length; a kernel's
    feature is the proportion of positive values of its output over a bias
    drawn from the training data's convolution quantiles. The
    ``n_kernels`` features are scaled and classified by a ridge regression
    whose penalty is chosen by leave-one-out cross-validation
    (``RidgeClassifierCV``, α over 10⁻³ … 10³). Almost deterministic: only the
    choice of training series for the biases is random.

    Parameters
    ----------
    n_kernels : int, default=10000
        Features per series (aeon rounds it down to a multiple of 84, at least
        84).
    max_dilations_per_kernel : int, default=32
        Most dilations per kernel.
    class_weight : dict, "balanced" or None, default=None
        Class weights of the ridge classifier.
    n_jobs : int or None, default=None
        Threads of the convolution transform; ``None`` means 1, ``-1`` all
        cores.
    random_state : int, RandomState instance or None, default=None
        Seeds the training series drawn for the biases.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
        Class labels.
    estimator_ : aeon.classification.convolution_based.MiniRocketClassifier
        The fitted aeon classifier.
    n_features_in_ : int
        Samples per record seen in ``fit``.

    Notes
    -----
    ``predict_proba`` is aeon's: the ridge classifier has no probabilities, so
    each row is 1 for the predicted class and 0 elsewhere. Series shorter
    than a kernel (9 samples) are padded with zeros at the end, as aeon
    advises.

    Examples
    --------
    >>> from pdm2learn.datasets import make_materials
    >>> from pdm2learn_aeon_classifiers import MiniRocketClassifier
    >>> data = make_materials("daily", n_per_class=10, random_state=0)
    >>> clf = MiniRocketClassifier(n_kernels=840, random_state=0)
    >>> clf.fit(data.waveforms[::2], data.target[::2]).score(
    ...     data.waveforms[1::2], data.target[1::2]) > 0.9
    True
    """

    def __init__(self, n_kernels=10_000, max_dilations_per_kernel=32,
                 class_weight=None, n_jobs=None, random_state=None):  # fmt: skip
        self.n_kernels = n_kernels
        self.max_dilations_per_kernel = max_dilations_per_kernel
        self.class_weight = class_weight
        self.n_jobs = n_jobs
        self.random_state = random_state

    def _check_params(self):
        check_positive_int(self.n_kernels, "n_kernels")
        check_positive_int(self.max_dilations_per_kernel, "max_dilations_per_kernel")

    def _to_aeon(self, X):
        # aeon refuses series shorter than a kernel and advises zero padding;
        # the convolutions already treat the samples beyond either end as 0.
        short = KERNEL_LENGTH - X.shape[1]
        if short > 0:
            X = np.pad(X, ((0, 0), (0, short)))
        return X[:, None, :]

    def _make_estimator(self, seed, n_jobs):
        return _MiniRocket(
            n_kernels=self.n_kernels,
            max_dilations_per_kernel=self.max_dilations_per_kernel,
            class_weight=self.class_weight,
            n_jobs=n_jobs,
            random_state=seed,
        )
