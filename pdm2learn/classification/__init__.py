"""Material and structure classification: SFA words, BOSS histograms, BOSS ensemble."""

from pdm2learn.classification._boss import BOSS, boss_distance
from pdm2learn.classification._boss_classifier import BOSSClassifier
from pdm2learn.classification._ensemble import BOSSEnsemble
from pdm2learn.classification._sfa import SFA
from pdm2learn.classification._sktime import SktimeClassifier

__all__ = [
    "BOSS",
    "SFA",
    "BOSSClassifier",
    "BOSSEnsemble",
    "SktimeClassifier",
    "boss_distance",
]
