"""Every public function and method says what it returns."""

import importlib
import inspect
import typing

import pytest

# The subpackages whose __all__ is the public API (the console script,
# pdm2learn.cli, has none: its API is the command line).
ANNOTATED = [
    "preprocessing", "tof", "rectification", "fusion", "pipeline",
    "classification", "calibration", "reconstruction", "hardware", "sources",
    "datasets", "simulation", "experiments", "plugins", "acoustics", "interop",
    "utils", "workflow",
]  # fmt: skip


def _public_callables(module):
    for name in module.__all__:
        value = getattr(module, name)
        if inspect.isclass(value):
            if issubclass(value, BaseException):
                continue
            for attr, member in vars(value).items():
                member = getattr(member, "__func__", member)
                if attr.startswith("_") or not callable(member):
                    continue
                function = inspect.unwrap(member)
                if inspect.isfunction(function):
                    yield f"{name}.{attr}", function
        elif callable(value):
            function = inspect.unwrap(value)
            if inspect.isfunction(function):
                yield name, function


@pytest.mark.parametrize("name", ANNOTATED)
def test_public_callables_have_a_return_annotation(name):
    module = importlib.import_module(f"pdm2learn.{name}")
    missing = [
        qualname
        for qualname, function in _public_callables(module)
        if function.__module__.startswith("pdm2learn")
        and "return" not in function.__annotations__
    ]
    assert not missing, f"pdm2learn.{name}: no return annotation on {missing}"


def test_fit_returns_self():
    from pdm2learn.rectification import PolynomialRectifier
    from pdm2learn.tof import CrossCorrelationToF

    for estimator in (CrossCorrelationToF, PolynomialRectifier):
        assert estimator.fit.__annotations__["return"] is typing.Self
