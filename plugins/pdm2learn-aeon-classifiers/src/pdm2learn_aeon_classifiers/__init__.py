"""aeon's MiniRocket, WEASEL 2.0 and cBOSS as pdm2learn material classifiers.

Installed, the package registers them in the ``pdm2learn.classifiers``
entry-point group as ``minirocket``, ``weasel2`` and ``cboss``, so
``pdm2learn.plugins.load("classifiers", "minirocket")`` returns
:class:`MiniRocketClassifier`. Each is a scikit-learn classifier of
``(n_records, n_timepoints)`` waveforms, like pdm2learn's ``BOSSEnsemble``.
"""

from pdm2learn_aeon_classifiers._adapter import BaseAeonClassifier
from pdm2learn_aeon_classifiers._cboss import CBOSSClassifier
from pdm2learn_aeon_classifiers._minirocket import MiniRocketClassifier
from pdm2learn_aeon_classifiers._weasel import WEASEL2Classifier

__all__ = [
    "BaseAeonClassifier",
    "CBOSSClassifier",
    "MiniRocketClassifier",
    "WEASEL2Classifier",
]
