"""The contract of a calibrator: centre points in, a beam direction and a frame out."""

from abc import ABCMeta, abstractmethod
from typing import ClassVar, Self

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, TransformerMixin
from sklearn.utils.validation import check_is_fitted

__all__ = ["XYZ", "BaseCalibrator"]

XYZ = ("x", "y", "z")  # the output columns, in mm


class BaseCalibrator(TransformerMixin, BaseEstimator, metaclass=ABCMeta):
    """Base class of the calibrators: from rig scans to where each shot points.

    The contract of the calibration stage, which this class enforces:

    - ``fit(points)`` takes a centre-point table, a pandas DataFrame with one
      row per centre point (columns ``frame``, ``kind``, ``theta`` in rad,
      ``d``, ``sx``, ``sy``, ``sz`` in mm and optional variances, as
      :func:`pdm2learn.calibration.center_points` makes it);
    - the fitted calibrator has ``v_``, the unit beam direction in the stage
      frame;
    - ``transform(points)`` takes shots (a DataFrame with ``d`` and the pose
      columns the calibrator needs, ``_transform_columns``) and gives their
      points as a DataFrame with columns ``x``, ``y``, ``z`` in mm and the
      index of ``points``, in the calibrator's frame (the stage frame, or the
      turntable's object frame). This is what a reconstructor consumes.

    A subclass defines ``__init__`` with its parameters (stored verbatim),
    declares them in ``_parameter_constraints``, and implements
    ``_fit(points)`` (returns ``self``, sets ``v_``) and
    ``_transform(points)`` (an ``(n, 3)`` array in mm). Both receive a
    DataFrame; ``_transform`` one that has the ``_transform_columns``.
    """

    _parameter_constraints: ClassVar[dict] = {}
    _transform_columns: ClassVar[tuple] = ("d", "sx", "sy", "sz")

    def fit(self, points, y=None) -> Self:
        """Validate the parameters and the table, then calibrate.

        Parameters
        ----------
        points : pandas.DataFrame
            Centre-point table.
        y : None
            Ignored.

        Returns
        -------
        self : object
        """
        self._validate_params()
        if not isinstance(points, pd.DataFrame):
            raise ValueError(
                "Expected the centre-point table as a pandas DataFrame with "
                "columns frame, kind, theta, d, sx, sy, sz; got "
                f"{type(points).__name__}. Build it with "
                "pdm2learn.calibration.center_points or pandas.DataFrame(...)."
            )
        return self._fit(points)

    def transform(self, points) -> pd.DataFrame:
        """Points of the shots ``S + d·v``, in the calibrator's frame.

        Parameters
        ----------
        points : pandas.DataFrame
            Shots with ``d`` (mm), the stage position ``sx``, ``sy``, ``sz``
            (mm) and whatever else the calibrator needs (``theta`` in rad for
            a turntable).

        Returns
        -------
        xyz : pandas.DataFrame
            Columns ``x``, ``y``, ``z`` in mm, with the index of ``points``.
        """
        check_is_fitted(self, "v_")
        columns = self._transform_columns
        if not isinstance(points, pd.DataFrame) or any(
            c not in points.columns for c in columns
        ):
            raise ValueError(
                f"{type(self).__name__}.transform needs a pandas DataFrame with "
                f"columns {', '.join(columns)} (lengths in mm, angles in rad)."
            )
        xyz = self._transform(points)
        return pd.DataFrame(xyz, index=points.index, columns=list(XYZ))

    def get_feature_names_out(self, input_features=None) -> np.ndarray:
        """Output column names: ``x``, ``y``, ``z``."""
        check_is_fitted(self, "v_")
        return np.asarray(XYZ, dtype=object)

    @abstractmethod
    def _fit(self, points):
        """Calibrate from a centre-point DataFrame; set ``v_``; return ``self``."""

    @abstractmethod
    def _transform(self, points):
        """``(n, 3)`` points in mm of a DataFrame of shots."""

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.input_tags.two_d_array = False
        return tags
