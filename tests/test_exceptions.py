"""pdm2learn.exceptions gathers the package's warnings and errors; the
subpackages that raise them export the very same classes."""

import warnings

import numpy as np
import pytest

from pdm2learn import calibration, datasets, exceptions, hardware, plugins
from pdm2learn.rectification import PolynomialRectifier

REEXPORTED = {
    calibration: ["CalibrationFitWarning"],
    datasets: ["ScanFileDamaged", "ScanFileInUse"],
    plugins: ["PluginLoadError"],
    hardware: [
        "BoardReset", "FirmwareError", "MotionError", "MotionTimeout",
        "RigDisconnected", "RigError", "SensorError", "SensorTimeout",
        "TurntableError",
    ],
}  # fmt: skip


@pytest.mark.parametrize(
    ("module", "name"),
    [(m, n) for m, names in REEXPORTED.items() for n in names],
    ids=lambda v: v if isinstance(v, str) else v.__name__,
)
def test_the_subpackages_export_the_same_class(module, name):
    assert name in module.__all__
    assert getattr(module, name) is getattr(exceptions, name)


def test_every_class_is_in_all_and_documented():
    public = {n for n in dir(exceptions) if not n.startswith("_")}
    assert set(exceptions.__all__) == public
    for name in exceptions.__all__:
        cls = getattr(exceptions, name)
        assert issubclass(cls, Exception) and cls.__doc__, name


def test_what_old_except_clauses_catch_still_catches():
    assert issubclass(exceptions.MissingModalityWarning, UserWarning)
    assert issubclass(exceptions.ScanFileDamaged, ValueError)
    assert issubclass(exceptions.ScanFileInUse, OSError)
    assert issubclass(exceptions.PluginLoadError, ImportError)
    assert issubclass(exceptions.SensorTimeout, exceptions.RigError)
    assert issubclass(exceptions.SensorTimeout, TimeoutError)


def test_the_missing_modality_warning_is_filtered_by_class():
    t = np.linspace(5e-6, 12e-6, 20)
    X = np.column_stack([np.full_like(t, np.nan), t])
    d = t * 1.48e6  # mm, linear in the time of flight
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.simplefilter("ignore", exceptions.MissingModalityWarning)
        PolynomialRectifier().fit(X, d)
    with pytest.warns(exceptions.MissingModalityWarning, match="Column 0"):
        PolynomialRectifier().fit(X, d)
