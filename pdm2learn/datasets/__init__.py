"""Dataset generators on the virtual sensor, in the style of ``sklearn.datasets``."""

from pdm2learn.datasets._ranging import make_ranging

__all__ = ["make_ranging"]
