"""Object reconstruction from calibrated ranging (paper §V-D/E)."""

from pdm2learn.reconstruction._reconstructor import (
    Reconstructor,
    contour_error,
    contour_scorer,
    register_contour,
)

__all__ = ["Reconstructor", "contour_error", "contour_scorer", "register_contour"]
