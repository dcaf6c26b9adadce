"""Tests for the entry-point plugin registry.

Plugins are installed for real, but only into ``tmp_path``: each test writes a
throwaway ``*.dist-info`` directory next to a module and puts that directory
on ``sys.path``, so ``importlib.metadata`` discovers it as it would any
installed package.
"""

import sys
import textwrap

import numpy as np
import pytest
from numpy.testing import assert_allclose
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from pdm2learn.plugins import (
    STAGES,
    PluginLoadError,
    available,
    describe,
    load,
    load_all,
    refresh,
)

GOOD_MODULE = """
import numpy as np
from sklearn.base import BaseEstimator, TransformerMixin


class Scale(TransformerMixin, BaseEstimator):
    def __init__(self, factor=2.0):
        self.factor = factor

    def fit(self, X, y=None):
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def transform(self, X):
        return np.asarray(X) * self.factor


def not_an_estimator():
    return None
"""


@pytest.fixture(autouse=True)
def _fresh_registry():
    # Discovery is cached per process; without this a plugin installed by one
    # test would still be listed in the next one.
    refresh()
    yield
    refresh()


@pytest.fixture
def install(tmp_path, monkeypatch):
    """Return a function that installs a fake distribution under ``tmp_path``.

    Each distribution gets its own directory, prepended to ``sys.path``: the
    one installed last is found first. It does not refresh the registry; the
    autouse fixture already starts every test with an empty cache. Imported
    plugin modules are dropped from ``sys.modules`` afterwards so that tests
    stay independent.
    """
    module_names = []

    def _install(entry_points, modules, name="mypkg", version="1.0"):
        root = tmp_path / name
        dist_info = root / f"{name}-{version}.dist-info"
        dist_info.mkdir(parents=True)
        (dist_info / "METADATA").write_text(
            f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n"
        )
        (dist_info / "entry_points.txt").write_text(
            "".join(
                f"[{group}]\n"
                + "".join(f"{ep} = {target}\n" for ep, target in eps.items())
                for group, eps in entry_points.items()
            )
        )
        for module, source in modules.items():
            (root / f"{module}.py").write_text(textwrap.dedent(source))
            module_names.append(module)
        monkeypatch.syspath_prepend(root)

    yield _install
    for module in module_names:
        sys.modules.pop(module, None)


def test_good_plugin_is_listed_loaded_and_usable(install):
    install(
        {"pdm2learn.tof": {"scale": "mypkg_good:Scale"}}, {"mypkg_good": GOOD_MODULE}
    )

    assert "scale" in available("tof")
    assert available("tof") == available("pdm2learn.tof")
    assert ("scale", "mypkg_good:Scale", "mypkg 1.0") in describe("tof")

    scale = load("tof", "scale")
    X = np.arange(6.0).reshape(3, 2)
    pipe = make_pipeline(scale(factor=3.0), StandardScaler(with_std=False))
    Xt = pipe.fit_transform(X)
    assert_allclose(Xt, 3.0 * (X - X.mean(axis=0)))
    assert pipe[0].n_features_in_ == 2


def test_listing_imports_nothing(install):
    install(
        {"pdm2learn.tof": {"scale": "mypkg_lazy:Scale"}}, {"mypkg_lazy": GOOD_MODULE}
    )

    assert "scale" in available("tof")
    describe("tof")
    assert "mypkg_lazy" not in sys.modules

    load("tof", "scale")
    assert "mypkg_lazy" in sys.modules


def test_discovery_is_cached_until_refresh(install):
    assert "late" not in available("rectifiers")
    install(
        {"pdm2learn.rectifiers": {"late": "mypkg_late:Scale"}},
        {"mypkg_late": GOOD_MODULE},
    )
    assert "late" not in available("rectifiers")
    refresh()
    assert "late" in available("rectifiers")


def test_broken_plugin_raises_plugin_load_error(install):
    install(
        {"pdm2learn.classifiers": {"broken": "mypkg_broken:Scale"}},
        {"mypkg_broken": "raise ImportError('needs libfoo')\n"},
    )

    with pytest.raises(PluginLoadError) as excinfo:
        load("classifiers", "broken")
    message = str(excinfo.value)
    for part in ("pdm2learn.classifiers", "'broken'", "mypkg_broken:Scale"):
        assert part in message
    assert "mypkg 1.0" in message
    assert "needs libfoo" in message
    assert isinstance(excinfo.value, ImportError)
    assert isinstance(excinfo.value.__cause__, ImportError)


def test_load_all_skips_broken_plugin_with_warning(install):
    install(
        {
            "pdm2learn.calibrators": {
                "good": "mypkg_mixed:Scale",
                "broken": "mypkg_missing:Scale",
            }
        },
        {"mypkg_mixed": GOOD_MODULE},
    )

    with pytest.warns(RuntimeWarning, match=r"mypkg 1\.0.*ModuleNotFoundError"):
        loaded = load_all("calibrators")
    # The built-in calibrators load too; only the broken plugin is left out.
    assert "good" in loaded
    assert "broken" not in loaded
    assert loaded["good"].__name__ == "Scale"


@pytest.mark.parametrize("target", ["mypkg_obj:not_an_estimator", "mypkg_obj:np"])
def test_non_estimator_plugin_is_rejected(install, target):
    install({"pdm2learn.tof": {"odd": target}}, {"mypkg_obj": GOOD_MODULE})

    with pytest.raises(PluginLoadError, match=r"not a subclass of.*BaseEstimator"):
        load("tof", "odd")


def test_unknown_name_lists_known_names(install):
    install(
        {"pdm2learn.sources": {"alpha": "m:A", "beta": "m:B"}},
        {},
    )

    # The known names are the third party's and the built-in sources, sorted.
    with pytest.raises(
        ValueError,
        match=r"Unknown pdm2learn\.sources plugin 'gamma'; "
        r"known: 'alpha', 'beta', .*'serial'.*entry-points",
    ):
        load("sources", "gamma")


@pytest.mark.parametrize("func", [available, describe, load_all])
def test_unknown_stage(func):
    with pytest.raises(ValueError, match=r"Unknown plugin stage 'tofu'.*rectifiers"):
        func("tofu")


def test_unknown_stage_in_load():
    with pytest.raises(ValueError, match=r"Unknown plugin stage 'pdm2learn\.nope'"):
        load("pdm2learn.nope", "anything")


def test_duplicate_name_keeps_first_and_warns(install):
    install(
        {"pdm2learn.tof": {"twin": "otherpkg_twin:Scale"}},
        {"otherpkg_twin": GOOD_MODULE},
        name="otherpkg",
        version="2.0",
    )
    # Installed last, so first on sys.path.
    install(
        {"pdm2learn.tof": {"twin": "mypkg_twin:Scale"}}, {"mypkg_twin": GOOD_MODULE}
    )

    with pytest.warns(RuntimeWarning, match=r"'twin'.*mypkg 1\.0.*otherpkg 2\.0"):
        names = available("tof")
    assert names.count("twin") == 1
    assert ("twin", "mypkg_twin:Scale", "mypkg 1.0") in describe("tof")
    load("tof", "twin")
    assert "mypkg_twin" in sys.modules
    assert "otherpkg_twin" not in sys.modules


def test_builtin_wins_name_clash(install):
    install(
        {"pdm2learn.tof": {"cross-correlation": "mypkg_clash:Scale"}},
        {"mypkg_clash": GOOD_MODULE},
    )

    with pytest.warns(RuntimeWarning, match=r"using the one from pdm2learn "):
        described = describe("tof")
    (builtin,) = [entry for entry in described if entry[0] == "cross-correlation"]
    assert builtin[1] == "pdm2learn.tof:CrossCorrelationToF"
    assert builtin[2].startswith("pdm2learn ")


def test_builtins_come_from_project_entry_points():
    assert "cross-correlation" in available("tof")
    assert "polynomial" in available("rectifiers")


def test_stages():
    assert STAGES == (
        "tof",
        "rectifiers",
        "classifiers",
        "calibrators",
        "reconstructors",
        "sources",
    )
