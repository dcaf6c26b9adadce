"""Object reconstruction from calibrated ranging (paper §V-D/E)."""

from pdm2learn.reconstruction._base import BaseReconstructor
from pdm2learn.reconstruction._reconstructor import (
    Reconstructor,
    contour_error,
    contour_scorer,
    register_contour,
)

__all__ = [
    "BaseReconstructor",
    "Reconstructor",
    "contour_error",
    "contour_scorer",
    "register_contour",
]
