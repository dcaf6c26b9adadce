"""The method of a workflow step: a registered plugin name or an estimator."""

import inspect

from sklearn.base import clone

from pdm2learn.plugins import load

__all__ = ["choose"]


def choose(stage, choice, random_state=None, **params):
    """An unfitted estimator of ``stage`` from a plugin name or an instance.

    Parameters
    ----------
    stage : str
        The plugin stage (``"classifiers"``, ``"calibrators"``,
        ``"reconstructors"``).
    choice : str or estimator
        A name ``pdm2learn.plugins.available(stage)`` lists, or an estimator,
        which is cloned so the caller's instance stays as it was.
    random_state : int or None, default=None
        Seeds a plugin chosen by name that takes a ``random_state`` (unless
        ``params`` sets it); an instance keeps its own.
    **params
        Parameters set on it (``pdm2 ... --set KEY=VALUE``).

    Returns
    -------
    estimator : estimator
        Unfitted.

    Raises
    ------
    ValueError
        If ``choice`` is a name no installed plugin has (the message lists the
        installed ones) or ``params`` holds a parameter it does not take.
    TypeError
        If ``choice`` is neither a name nor an estimator.
    """
    if isinstance(choice, str):
        cls = load(stage, choice)
        known = [name for name in inspect.signature(cls).parameters
                 if name not in ("args", "kwargs")]  # fmt: skip
        what = f"The {stage} plugin {choice!r} ({cls.__name__})"
        if "random_state" in known:
            params.setdefault("random_state", random_state)
    elif hasattr(choice, "get_params") and not isinstance(choice, type):
        known = sorted(choice.get_params(deep=False))
        what = f"{type(choice).__name__}"
        cls = None
    else:
        raise TypeError(
            f"A {stage} choice is a plugin name (pdm2learn.plugins.available"
            f"({stage!r})) or an estimator instance, got {choice!r}."
        )
    unknown = sorted(set(params) - set(known))
    if unknown:
        raise ValueError(
            f"{what} has no parameter {', '.join(map(repr, unknown))}; its "
            f"parameters are {', '.join(known) or 'none'}."
        )
    if cls is not None:
        return cls(**params)
    return clone(choice).set_params(**params)
