"""The example plugin packages in ``plugins/``, built and installed for real.

Each package is copied out of the source tree (its build leaves nothing
behind), built and installed with pip into ``tmp_path`` — offline: no index,
no build isolation, the dev venv's setuptools — and that directory is put on
``sys.path``, so ``importlib.metadata`` discovers the package as it would any
installed one. The tests then use it only by its entry-point name, and run
the package's own tests against the installed copy.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sklearn.base import clone

from pdm2learn.datasets import make_materials, make_ranging
from pdm2learn.pipeline import make_ranging_pipeline
from pdm2learn.plugins import available, describe, load, refresh
from pdm2learn.preprocessing import BandPassFilter
from pdm2learn.workflow import train_classifier
from tests.conftest import python_blocks

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"


def _installed(tmp_path_factory, package, module):
    """Build and install ``plugins/<package>`` offline; yield its site directory."""
    source = tmp_path_factory.mktemp("source") / package
    shutil.copytree(PLUGINS / package, source)
    site = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--no-index", "--no-build-isolation", "--target", str(site), str(source)],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    sys.path.insert(0, str(site))
    refresh()
    yield site, source
    sys.path.remove(str(site))
    for name in [m for m in sys.modules if m.startswith(module)]:
        del sys.modules[name]
    refresh()


@pytest.fixture(scope="module")
def envelope_plugin(tmp_path_factory):
    yield from _installed(
        tmp_path_factory, "pdm2learn-envelope-tof", "pdm2learn_envelope_tof"
    )


@pytest.fixture(scope="module")
def spline_plugin(tmp_path_factory):
    yield from _installed(
        tmp_path_factory, "pdm2learn-spline-rectifier", "pdm2learn_spline_rectifier"
    )


@pytest.fixture(scope="module")
def aeon_plugin(tmp_path_factory):
    pytest.importorskip("aeon", reason="the aeon classifiers run on aeon (dev extra)")
    yield from _installed(
        tmp_path_factory, "pdm2learn-aeon-classifiers", "pdm2learn_aeon_classifiers"
    )


@pytest.fixture(scope="module")
def ranging_data():
    return make_ranging(random_state=0), make_ranging(random_state=1)


# ------------------------------------------------------ envelope ToF


def test_installed_package_is_discovered_by_name(envelope_plugin):
    assert "envelope" in available("tof")
    entry = dict((name, rest) for name, *rest in describe("tof"))["envelope"]
    assert entry == ["pdm2learn_envelope_tof:EnvelopeToF",
                     "pdm2learn-envelope-tof 0.1.0"]  # fmt: skip
    estimator = load("tof", "envelope")(fs=3.6e6)
    assert clone(estimator).get_params()["fs"] == 3.6e6


def test_plugin_ranges_in_the_pipeline(envelope_plugin, ranging_data):
    train, test = ranging_data
    ranging = make_ranging_pipeline(train.fs, tof="envelope")
    assert type(ranging.named_steps["tof"]).__name__ == "EnvelopeToF"
    ranging.fit(train.waveforms, train.distance)
    distances = ranging.transform(test.waveforms)  # d_oa, d_us, fused d in mm
    error = np.abs(distances - test.distance[:, None])
    assert not np.isnan(distances).any()
    # The envelope peak ignores the pulse shape: a few times the built-in
    # cross-correlation's 0.02 mm, still well within the paper's 0.2 mm.
    assert np.max(error, axis=0).max() < 0.15
    builtin = make_ranging_pipeline(train.fs).fit(train.waveforms, train.distance)
    assert np.max(error[:, 2]) > np.max(np.abs(builtin.predict(test.waveforms)
                                               - test.distance))  # fmt: skip


def test_plugin_reports_absent_pulses_and_bad_input(envelope_plugin, ranging_data):
    train, _ = ranging_data
    X = BandPassFilter(fs=train.fs).fit_transform(train.waveforms)
    tof_class = load("tof", "envelope")
    fitted = tof_class(fs=train.fs).fit(X, train.distance)
    np.testing.assert_array_equal(
        fitted.transform(X[:3, None, :]), fitted.transform(X[:3])
    )
    quiet = np.random.default_rng(0).normal(scale=1e-3, size=(2, X.shape[1]))
    assert np.isnan(fitted.transform(quiet)).all()  # noise only: no pulse
    with pytest.raises(ValueError, match=r"call fit\(X, y\) with y = target distance"):
        tof_class(fs=train.fs).fit(X)
    with pytest.raises(
        ValueError,
        match=r"The 'fs' parameter of EnvelopeToF must be a float in the range "
        r"\[1000, 1e\+11\] in hertz \(Hz\)",
    ):
        tof_class(fs=0).fit(X, train.distance)


# ------------------------------------------------------ spline rectifier


def test_spline_rectifier_is_discovered_by_name(spline_plugin):
    assert "spline" in available("rectifiers")
    entry = dict((name, rest) for name, *rest in describe("rectifiers"))["spline"]
    assert entry == ["pdm2learn_spline_rectifier:SplineRectifier",
                     "pdm2learn-spline-rectifier 0.1.0"]  # fmt: skip
    rectifier = load("rectifiers", "spline")(smoothing=0.1, temperature=21.0)
    assert clone(rectifier).get_params()["smoothing"] == 0.1


def test_spline_rectifier_ranges_in_the_pipeline(spline_plugin, ranging_data):
    train, test = ranging_data
    ranging = make_ranging_pipeline(train.fs, rectifier="spline")
    assert type(ranging.named_steps["rectify"]).__name__ == "SplineRectifier"
    ranging.fit(train.waveforms, train.distance)
    distances = ranging.set_output(transform="pandas").transform(test.waveforms)
    assert list(distances.columns) == ["d_oa", "d_us", "d"]
    error = np.abs(distances.to_numpy() - test.distance[:, None])
    assert np.all(np.isfinite(error))
    # Within the paper's 0.16 mm (OA) and 0.2 mm (US) by an order of magnitude.
    assert error.max(axis=0).max() < 0.02, error.max(axis=0)


@pytest.mark.parametrize(
    "fixture",
    ["envelope_plugin", "spline_plugin",
     pytest.param("aeon_plugin", marks=pytest.mark.slow)],
)  # fmt: skip
def test_plugin_own_tests_pass(fixture, request):
    site, source = request.getfixturevalue(fixture)
    worktree = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(worktree)])}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
         str(source / "tests")],
        cwd=source, env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    assert " passed" in done.stdout
    assert not re.search(r"\b\d+ failed", done.stdout), done.stdout  # xfailed is fine


# ------------------------------------------------------ aeon classifiers


def test_aeon_classifiers_are_discovered_by_name(aeon_plugin):
    entries = {name: rest for name, *rest in describe("classifiers")}
    for name, target in [("minirocket", "MiniRocketClassifier"),
                         ("weasel2", "WEASEL2Classifier"),
                         ("cboss", "CBOSSClassifier")]:  # fmt: skip
        assert entries[name] == [f"pdm2learn_aeon_classifiers:{target}",
                                 "pdm2learn-aeon-classifiers 0.1.0"]  # fmt: skip
    # The built-ins keep their names next to the plugin's.
    assert {"boss", "boss-ensemble"} <= set(available("classifiers"))
    for name in ("minirocket", "weasel2", "cboss"):
        classifier = load("classifiers", name)(random_state=3)
        assert clone(classifier).get_params()["random_state"] == 3


def test_aeon_classifier_trains_by_name_in_the_workflow(aeon_plugin):
    scan = make_materials("daily", n_per_class=10, random_state=5)
    result = train_classifier(scan, classifier="minirocket", window=None, cv=3,
                              random_state=0, n_kernels=840)  # fmt: skip
    assert type(result.model[-1]).__name__ == "MiniRocketClassifier"
    assert result.model[-1].n_kernels == 840
    # Five targets whose OA strength differs ×1 … ×100: chance would be 0.2.
    assert result.accuracy >= 0.9
    assert set(result.model.predict(scan.waveforms)) <= set(result.labels)


# ------------------------------------------------------ the READMEs' examples


@pytest.mark.parametrize(
    "package, fixture",
    [
        ("pdm2learn-envelope-tof", "envelope_plugin"),
        ("pdm2learn-spline-rectifier", "spline_plugin"),
        ("pdm2learn-aeon-classifiers", "aeon_plugin"),
    ],
)
def test_readme_examples_run_with_the_package_installed(
    package, fixture, request, run_examples
):
    request.getfixturevalue(fixture)
    readme = PLUGINS / package / "README.md"
    assert python_blocks(readme), f"{package}'s README shows how to use it"
    run_examples(readme)
