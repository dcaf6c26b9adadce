"""Plugin registry: find and load estimators for each pipeline stage.

Every stage of the pipeline has an entry-point group, ``pdm2learn.<stage>``
for each stage in :data:`STAGES` (``tof``, ``rectifiers``, ``classifiers``,
``calibrators``, ``reconstructors``, ``sources``). pdm2learn registers its own
built-in methods through these same groups, so a third-party method is found
and loaded exactly like a built-in one.

Writing a plugin
----------------
Subclass the stage's base class, which is its contract: it validates the
parameters and the input and calls the methods you implement
(:class:`pdm2learn.tof.BaseToFEstimator`,
:class:`pdm2learn.rectification.BaseRectifier`,
:class:`pdm2learn.calibration.BaseCalibrator`,
:class:`pdm2learn.reconstruction.BaseReconstructor`,
:class:`pdm2learn.sources.Source`; a classifier is a scikit-learn classifier
of series). Declare it in your package's ``pyproject.toml``::

    [project.entry-points."pdm2learn.tof"]
    my-method = "my_package.tof:MyToF"

Once the package is installed (``pip install my-package``) the method is
listed by ``available("tof")`` and returned by ``load("tof", "my-method")``.
Listing reads package metadata only; your module is imported on first
``load``. A name already used by pdm2learn itself stays bound to the built-in.
In an already running session, call :func:`refresh` after installing. Test
the plugin with :func:`pdm2learn.utils.estimator_checks.parametrize_with_checks`,
which runs scikit-learn's checks and those of its stage.
"""

from pdm2learn.exceptions import PluginLoadError
from pdm2learn.plugins._registry import (
    STAGES,
    available,
    describe,
    load,
    load_all,
    refresh,
)

__all__ = [
    "STAGES",
    "PluginLoadError",
    "available",
    "describe",
    "load",
    "load_all",
    "refresh",
]
