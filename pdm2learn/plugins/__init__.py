"""Plugin registry: find and load estimators for each pipeline stage.

Every stage of the pipeline has an entry-point group, ``pdm2learn.<stage>``
for each stage in :data:`STAGES` (``tof``, ``rectifiers``, ``classifiers``,
``calibrators``, ``reconstructors``, ``sources``). pdm2learn registers its own
built-in methods through these same groups, so a third-party method is found
and loaded exactly like a built-in one.

Writing a plugin
----------------
Implement the method as a scikit-learn estimator (a subclass of
:class:`sklearn.base.BaseEstimator`) and declare it in your package's
``pyproject.toml``::

    [project.entry-points."pdm2learn.tof"]
    my-method = "my_package.tof:MyToF"

Once the package is installed (``pip install my-package``) the method is
listed by ``available("tof")`` and returned by ``load("tof", "my-method")``.
Listing reads package metadata only; your module is imported on first
``load``. A name already used by pdm2learn itself stays bound to the built-in.
In an already running session, call :func:`refresh` after installing.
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
