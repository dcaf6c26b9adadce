"""Scaling out: the parallel parts run unchanged on a Dask cluster.

Embarrassingly parallel work goes through joblib, so switching joblib's backend
to a ``dask.distributed`` cluster is all a user who outgrows one machine does.
"""

import numpy as np
import pytest
from dask import distributed
from joblib import parallel_config

from pdm2learn.classification import BOSSClassifier
from pdm2learn.datasets import make_ranging
from pdm2learn.experiments import material_experiment
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.tof import CrossCorrelationToF


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    )
    with cluster, distributed.Client(cluster) as client:
        yield client


def _two_classes(rng):
    """Noisy sine bursts of two frequencies: a small, separable problem."""
    t = np.linspace(0.0, 1.0, 64)
    X = np.concatenate(
        [np.sin(2 * np.pi * f * t) + 0.3 * rng.standard_normal((12, t.size))
         for f in (3.0, 7.0)]
    )  # fmt: skip
    return X, np.repeat(["slow", "fast"], 12)


def test_material_experiment_trials_run_on_the_cluster(client):
    X, y = _two_classes(np.random.default_rng(0))
    params = dict(n_trials=6, classifier=BOSSClassifier(window_size=16, word_length=4),
                  random_state=0)  # fmt: skip
    local = material_experiment(X, y, n_jobs=1, **params)
    with distributed.get_task_stream(client) as stream, parallel_config("dask"):
        remote = material_experiment(X, y, n_jobs=-1, **params)
    assert len(stream.data) >= 6  # the trials ran as tasks on the cluster
    np.testing.assert_array_equal(remote.accuracies, local.accuracies)
    np.testing.assert_array_equal(remote.confusion, local.confusion)
    assert remote.accuracy > 0.9


def test_batch_tof_runs_on_the_cluster(client):
    data = make_ranging(n_repeats=20, random_state=0)  # 420 waveforms: 2 chunks
    X = BandPassFilter(fs=data.fs).fit_transform(data.waveforms)
    tof = CrossCorrelationToF(fs=data.fs, n_jobs=2).fit(X, data.distance)
    local = tof.transform(X)
    with distributed.get_task_stream(client) as stream, parallel_config("dask"):
        remote = tof.transform(X)
    assert len(stream.data) >= 2  # one task per chunk of waveforms
    np.testing.assert_array_equal(remote, local)
