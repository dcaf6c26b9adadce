"""Entry-point discovery and lazy loading of pipeline-stage plugins."""

import functools
import importlib
import warnings
from importlib.metadata import entry_points

from sklearn.base import BaseEstimator

from pdm2learn.exceptions import PluginLoadError

__all__ = [
    "STAGES",
    "available",
    "describe",
    "load",
    "load_all",
    "refresh",
]

STAGES = (
    "tof",
    "rectifiers",
    "classifiers",
    "calibrators",
    "reconstructors",
    "sources",
)

_GROUP_PREFIX = "pdm2learn."
# Our own distribution wins name clashes so that installing a third-party
# package can never silently replace a built-in method.
_HOST_DISTRIBUTION = "pdm2learn"


def _group(stage):
    """Map a short stage name or a full entry-point group name to the group."""
    if stage in STAGES:
        return _GROUP_PREFIX + stage
    if isinstance(stage, str) and stage.removeprefix(_GROUP_PREFIX) in STAGES:
        return stage
    raise ValueError(
        f"Unknown plugin stage {stage!r}; expected one of {', '.join(STAGES)} "
        f"(or the full entry-point group name, e.g. {_GROUP_PREFIX + STAGES[0]!r})."
    )


def _distribution(entry_point):
    """``"name version"`` of the distribution that registered an entry point."""
    dist = entry_point.dist
    # ``EntryPoint.dist`` is optional in the importlib.metadata API.
    if dist is None:
        return "an unknown distribution"
    return f"{dist.name} {dist.version}"


def _is_host(entry_point):
    dist = entry_point.dist
    return dist is not None and dist.name.lower() == _HOST_DISTRIBUTION


@functools.cache
def _discover(group):
    """Entry points registered in ``group``, by name; reads metadata only.

    Cached because scanning every distribution on ``sys.path`` is slow and the
    answer only changes when packages are installed; :func:`refresh` clears it.
    """
    found = {}
    for entry_point in entry_points(group=group):
        kept = found.get(entry_point.name)
        if kept is None:
            found[entry_point.name] = entry_point
            continue
        dropped = entry_point
        if _is_host(entry_point) and not _is_host(kept):
            kept, dropped = entry_point, kept
            found[entry_point.name] = entry_point
        warnings.warn(
            f"Plugin {entry_point.name!r} of group {group!r} is registered by "
            f"both {_distribution(kept)} ({kept.value}) and "
            f"{_distribution(dropped)} ({dropped.value}); using the one from "
            f"{_distribution(kept)}.",
            RuntimeWarning,
            # Point at the caller of the public function, not at the registry.
            stacklevel=3,
        )
    return found


def refresh() -> None:
    """Forget discovered plugins so the next call rescans installed packages.

    Call this after installing or removing a plugin package in a running
    session.
    """
    _discover.cache_clear()
    # A package installed after start-up lives in directories whose listings
    # the import system may already have cached.
    importlib.invalidate_caches()


def available(stage) -> list:
    """Names of the plugins registered for a pipeline stage.

    Only package metadata is read; no plugin module is imported.

    Parameters
    ----------
    stage : str
        Short stage name (one of :data:`STAGES`, e.g. ``"tof"``) or the full
        entry-point group name (e.g. ``"pdm2learn.tof"``).

    Returns
    -------
    names : list of str
        Sorted plugin names.

    Raises
    ------
    ValueError
        If ``stage`` is not a known stage.
    """
    return sorted(_discover(_group(stage)))


def describe(stage) -> list:
    """Name, target and providing distribution of every plugin of a stage.

    Like :func:`available`, this imports no plugin module.

    Parameters
    ----------
    stage : str
        Short stage name or full entry-point group name.

    Returns
    -------
    plugins : list of tuple of (str, str, str)
        ``(name, "module:attr", "distribution version")``, sorted by name.

    Raises
    ------
    ValueError
        If ``stage`` is not a known stage.
    """
    found = _discover(_group(stage))
    return [
        (name, found[name].value, _distribution(found[name])) for name in sorted(found)
    ]


def load(stage, name) -> type:
    """Import one plugin and return its estimator class.

    Only the module of the requested plugin is imported.

    Parameters
    ----------
    stage : str
        Short stage name or full entry-point group name.
    name : str
        Plugin name, as listed by :func:`available`.

    Returns
    -------
    cls : type
        A subclass of :class:`sklearn.base.BaseEstimator` (of
        :class:`pdm2learn.sources.Source` for the ``sources`` stage).

    Raises
    ------
    ValueError
        If ``stage`` is unknown or no plugin called ``name`` is registered.
    PluginLoadError
        If importing the plugin fails or it is not an estimator class.
    """
    group = _group(stage)
    found = _discover(group)
    if name not in found:
        known = ", ".join(repr(known) for known in sorted(found)) or "none"
        raise ValueError(
            f"Unknown {group} plugin {name!r}; known: {known}. A package "
            f"provides one by declaring it under "
            f'[project.entry-points."{group}"] in its pyproject.toml; install '
            f"that package and call pdm2learn.plugins.refresh()."
        )
    entry_point = found[name]
    where = (
        f"{group} plugin {name!r} ({entry_point.value}) from "
        f"{_distribution(entry_point)}"
    )
    try:
        obj = entry_point.load()
    # Plugin code is arbitrary third-party code; whatever it raises, the user
    # needs to know which package to blame.
    except Exception as exc:
        raise PluginLoadError(
            f"Could not load {where}: {type(exc).__name__}: {exc}"
        ) from exc
    base, base_name = _base_class(group)
    if not (isinstance(obj, type) and issubclass(obj, base)):
        raise PluginLoadError(
            f"Could not load {where}: it is {obj!r}, not a subclass of {base_name}."
        )
    return obj


def _base_class(group):
    """What a plugin of ``group`` must subclass: a source, or an estimator."""
    if group == _GROUP_PREFIX + "sources":
        from pdm2learn.sources import Source

        return Source, "pdm2learn.sources.Source"
    return BaseEstimator, "sklearn.base.BaseEstimator"


def load_all(stage) -> dict:
    """Import every plugin of a stage, skipping broken ones.

    Parameters
    ----------
    stage : str
        Short stage name or full entry-point group name.

    Returns
    -------
    plugins : dict of str to type
        Estimator class of each plugin that loaded, by name.

    Raises
    ------
    ValueError
        If ``stage`` is not a known stage.

    Warns
    -----
    RuntimeWarning
        For each plugin that fails to load, naming its distribution and the
        error; a broken third-party package must not break the host.
    """
    loaded = {}
    for name in available(stage):
        try:
            loaded[name] = load(stage, name)
        except PluginLoadError as exc:
            warnings.warn(f"{exc} Skipping it.", RuntimeWarning, stacklevel=2)
    return loaded
