"""The contract of a reconstructor: ranged shots in, object-frame points out."""

from abc import ABCMeta, abstractmethod
from pathlib import Path
from typing import ClassVar, Self

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator
from sklearn.utils.validation import check_is_fitted

__all__ = ["POINT_COLUMNS", "SHOT_POSE", "BaseReconstructor"]

SHOT_POSE = ("sx", "sy", "sz", "theta")  # mm, mm, mm, rad
POINT_COLUMNS = ("shot", "modality", "slice", "x", "y", "z")


class BaseReconstructor(BaseEstimator, metaclass=ABCMeta):
    """Base class of the reconstructors: ranged shots to points of the object.

    The contract of the reconstruction stage, which this class enforces:

    - input: a pandas DataFrame of shots with the pose columns ``sx``,
      ``sy``, ``sz`` (mm) and ``theta`` (rad), a distance column ``d_<m>``
      in mm per modality ``m`` (``NaN`` where the modality did not respond)
      and optionally ``slice`` (scan-slice id);
    - output of ``transform``: a DataFrame of points with columns ``shot``
      (the row label in the input), ``modality``, ``slice``, ``x``, ``y``,
      ``z`` (mm), one row per shot and responding modality: a ``NaN``
      distance is dropped, never guessed;
    - :meth:`contours` and :meth:`export` work on any such table.

    A subclass defines ``__init__`` with its parameters (stored verbatim),
    declares them in ``_parameter_constraints``, and implements ``_fit(X)``
    (returns ``self``) and ``_transform(X)`` (the points table); both receive
    a DataFrame that has the pose columns.
    """

    _parameter_constraints: ClassVar[dict] = {}

    def fit(self, X, y=None) -> Self:
        """Validate the parameters and the shot table, then fit.

        Parameters
        ----------
        X : pandas.DataFrame
            Shots with ``sx``, ``sy``, ``sz`` (mm), ``theta`` (rad), ``d_<m>``
            (mm) per modality and optionally ``slice`` (scan-slice id).
        y : None
            Ignored.

        Returns
        -------
        self : object
        """
        self._validate_params()
        _check_shots(X)
        return self._fit(X)

    def transform(self, X) -> pd.DataFrame:
        """Object-frame points of every shot and responding modality.

        Parameters
        ----------
        X : pandas.DataFrame
            Shots, as in ``fit``.

        Returns
        -------
        points : pandas.DataFrame
            Columns ``shot`` (row label in ``X``), ``modality``, ``slice``,
            ``x``, ``y``, ``z`` (mm).
        """
        check_is_fitted(self)
        _check_shots(X)
        points = self._transform(X)
        if list(points.columns) != list(POINT_COLUMNS):
            raise RuntimeError(
                f"{type(self).__name__}._transform returned columns "
                f"{list(points.columns)}; a reconstructor returns "
                f"{', '.join(POINT_COLUMNS)}."
            )
        return points

    def contours(self, points) -> dict:
        """Points ordered into contours, one per modality and scan slice.

        Within a slice the points are ordered by their polar angle about the
        turntable axis (the order in which a turntable scan meets them).

        Parameters
        ----------
        points : pandas.DataFrame
            Points, as ``transform`` returns them.

        Returns
        -------
        contours : dict
            ``{(modality, slice): ndarray (n, 3)}`` in mm.
        """
        out = {}
        for key, group in points.groupby(["modality", "slice"], sort=True):
            xyz = group[["x", "y", "z"]].to_numpy(float)
            order = np.argsort(np.arctan2(xyz[:, 1], xyz[:, 0]))
            out[key] = xyz[order]
        return out

    def export(self, points, path) -> Path:
        """Write points to ``.ply`` (ASCII, with a modality property) or ``.csv``.

        Parameters
        ----------
        points : pandas.DataFrame
            Points, as ``transform`` returns them.
        path : str or path-like
            Where to write; the suffix chooses the format.

        Returns
        -------
        path : pathlib.Path
        """
        path = Path(path)
        if path.suffix.lower() == ".csv":
            points.to_csv(path, index=False)
        elif path.suffix.lower() == ".ply":
            codes = {m: i for i, m in enumerate(sorted(points["modality"].unique()))}
            header = [
                "ply",
                "format ascii 1.0",
                "comment units mm; modality "
                + " ".join(f"{i}={m}" for m, i in codes.items()),
                f"element vertex {len(points)}",
                "property float x",
                "property float y",
                "property float z",
                "property uchar modality",
                "end_header",
            ]
            body = [
                f"{x:.5f} {y:.5f} {z:.5f} {codes[m]}"
                for x, y, z, m in points[["x", "y", "z", "modality"]].itertuples(
                    index=False
                )
            ]
            path.write_text("\n".join(header + body) + "\n")
        else:
            raise ValueError(
                f"Unknown export format {path.suffix!r}: use .ply or .csv."
            )
        return path

    @abstractmethod
    def _fit(self, X):
        """Fit on a shot DataFrame that has the pose columns; return ``self``."""

    @abstractmethod
    def _transform(self, X):
        """The points table of a shot DataFrame that has the pose columns."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        return tags


def _check_shots(X):
    if not isinstance(X, pd.DataFrame) or any(c not in X.columns for c in SHOT_POSE):
        raise ValueError(
            "Expected a pandas DataFrame of shots with columns sx, sy, sz (mm), "
            "theta (rad) and d_oa / d_us (mm)."
        )
