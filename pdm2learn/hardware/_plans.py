"""Scan plans: the poses (mm) and turntable angles (rad) a scan visits."""

import json

import numpy as np

__all__ = ["ScanPlan"]

KINDS = ("tip", "edge", "scan")


class ScanPlan:
    """An ordered list of scan points.

    Each point is a stage target ``(x, y, z)`` in mm, a turntable angle in rad,
    a calibration ``frame`` number and a ``kind`` (``"tip"``, ``"edge"`` or
    ``"scan"``). Build plans with the class methods; a plan round-trips through
    :meth:`to_json` / :meth:`from_json` (it is stored in every scan file).

    Parameters
    ----------
    targets : array-like of shape (n, 3)
        Stage positions in mm.
    angles : array-like of shape (n,) or None
        Turntable angles in rad (default 0).
    frames : array-like of int, shape (n,), or None
        Calibration frame of each point (default 0).
    kinds : sequence of str or None
        Kind of each point (default ``"scan"``).
    name : str, default="scan"
    """

    def __init__(self, targets, angles=None, frames=None, kinds=None, name="scan"):
        targets = np.asarray(targets, dtype=float)
        if targets.ndim != 2 or targets.shape[1] != 3 or len(targets) == 0:
            raise ValueError(
                f"targets must have shape (n, 3) in mm with n >= 1, got "
                f"{targets.shape}."
            )
        if not np.all(np.isfinite(targets)):
            raise ValueError("targets must be finite positions in mm.")
        n = len(targets)
        angles = np.zeros(n) if angles is None else np.asarray(angles, dtype=float)
        frames = np.zeros(n, int) if frames is None else np.asarray(frames, int)
        kinds = ["scan"] * n if kinds is None else [str(k) for k in kinds]
        if angles.shape != (n,) or frames.shape != (n,) or len(kinds) != n:
            raise ValueError(
                f"angles, frames and kinds need one entry per target ({n})."
            )
        if not np.all(np.isfinite(angles)):
            raise ValueError("angles must be finite, in rad.")
        if bad := sorted(set(kinds) - set(KINDS)):
            raise ValueError(f"kinds must be from {KINDS}, got {bad}.")
        self.targets = targets
        self.angles = angles
        self.frames = frames
        self.kinds = kinds
        self.name = str(name)

    def __len__(self):
        return len(self.targets)

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, {len(self)} points)"

    def __eq__(self, other):
        return isinstance(other, ScanPlan) and self.to_json() == other.to_json()

    @classmethod
    def raster(cls, x, z, y, angle=0.0, name="raster"):
        """X–Z raster at fixed ``y``: serpentine over ``x`` for each ``z``.

        Parameters
        ----------
        x, z : array-like of float
            Grid coordinates in mm.
        y : float
            Stage y in mm.
        angle : float, default=0.0
            Turntable angle in rad.
        """
        x, z = np.atleast_1d(x).astype(float), np.atleast_1d(z).astype(float)
        rows = [
            np.column_stack([x[:: -1 if i % 2 else 1], np.full(x.size, y),
                             np.full(x.size, zi)])
            for i, zi in enumerate(z)
        ]  # fmt: skip
        targets = np.concatenate(rows)
        return cls(targets, np.full(len(targets), angle), name=name)

    @classmethod
    def rotary(cls, angles, z, x, y, name="rotary"):
        """Object scan: at each height ``z``, turn the table through ``angles``.

        Parameters
        ----------
        angles : array-like of float
            Turntable angles in rad.
        z : array-like of float
            Heights in mm.
        x, y : float
            Fixed stage x and y in mm.
        """
        angles, z = np.atleast_1d(angles).astype(float), np.atleast_1d(z).astype(float)
        zz, aa = np.meshgrid(z, angles, indexing="ij")
        n = zz.size
        targets = np.column_stack([np.full(n, x), np.full(n, y), zz.ravel()])
        return cls(targets, aa.ravel(), name=name)

    @classmethod
    def calibration(cls, tip_points, edge_points, angles, name="calibration"):
        """Calibration frames (``TurntableCalibrator``'s ``tip`` and ``edge``).

        Frame ``i`` (``kind="tip"``) is tip point ``i`` at angle 0; then for
        each of ``angles`` one ``edge`` frame visits all ``edge_points``.

        Parameters
        ----------
        tip_points : array-like of shape (n_tip, 3)
            Stage positions in mm over the calibration tip.
        edge_points : array-like of shape (n_edge, 3)
            Stage positions in mm along an edge of the calibration object.
        angles : array-like of float
            Turntable angles in rad of the edge frames.
        """
        tip = np.asarray(tip_points, float).reshape(-1, 3)
        edge = np.asarray(edge_points, float).reshape(-1, 3)
        angles = np.atleast_1d(angles).astype(float)
        targets = [tip] + [edge] * angles.size
        n_edge = len(edge)
        return cls(
            np.concatenate(targets),
            np.concatenate([np.zeros(len(tip)), np.repeat(angles, n_edge)]),
            np.concatenate([
                np.arange(len(tip)),
                len(tip) + np.repeat(np.arange(angles.size), n_edge),
            ]),
            ["tip"] * len(tip) + ["edge"] * (n_edge * angles.size),
            name=name,
        )  # fmt: skip

    def to_json(self):
        """The plan as a JSON string."""
        return json.dumps(
            {
                "name": self.name,
                "targets": self.targets.tolist(),
                "angles": self.angles.tolist(),
                "frames": self.frames.tolist(),
                "kinds": self.kinds,
            }
        )

    @classmethod
    def from_json(cls, text):
        """Inverse of :meth:`to_json` (also takes the decoded mapping)."""
        d = json.loads(text) if isinstance(text, str | bytes) else text
        return cls(d["targets"], d["angles"], d["frames"], d["kinds"], d["name"])
