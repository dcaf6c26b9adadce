"""Rotations, Plücker lines and the small 3-D helpers the calibrators share.

All lengths are in mm and angles in rad. A line is held in Plücker form
``(q, m)``: unit direction ``q`` and moment ``m = X × q`` for any point ``X`` on
it, so ``q · m = 0`` and the point of the line closest to the origin is
``q × m``.
"""

import numpy as np

__all__ = [
    "cross_matrix",
    "fit_line",
    "line_point",
    "object_basis",
    "rotation",
    "tangent_basis",
    "unit",
]


def unit(vector):
    """``vector`` scaled to unit length along its last axis."""
    vector = np.asarray(vector, dtype=float)
    return vector / np.linalg.norm(vector, axis=-1, keepdims=True)


def cross_matrix(vector):
    """Skew-symmetric matrix ``[a]×`` with ``[a]× b = a × b``."""
    x, y, z = vector
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rotation(axis, angle):
    """Rodrigues rotation matrices about a unit ``axis`` (paper eq. 9).

    Parameters
    ----------
    axis : array-like of shape (3,)
        Unit rotation axis.
    angle : float or array-like of shape (n,)
        Right-handed rotation angle(s) in rad.

    Returns
    -------
    R : ndarray of shape (3, 3) or (n, 3, 3)
    """
    k = cross_matrix(axis)
    angle = np.asarray(angle, dtype=float)
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def tangent_basis(direction):
    """Two unit vectors completing ``direction`` to a right-handed frame."""
    direction = unit(direction)
    helper = np.eye(3)[np.argmin(np.abs(direction))]
    first = unit(np.cross(direction, helper))
    return first, np.cross(direction, first)


def object_basis(axis):
    """Axes of the turntable (object) frame expressed in the stage frame.

    ``z`` is the rotation axis, ``x`` the stage ``X`` axis made perpendicular
    to it and ``y = z × x``. Returns the 3 × 3 matrix whose columns are
    ``x, y, z``.
    """
    z = unit(axis)
    x = unit(np.array([1.0, 0.0, 0.0]) - z[0] * z)
    return np.column_stack([x, np.cross(z, x), z])


def fit_line(points):
    """Least-squares line through points by SVD (paper eqs. 6–7).

    Parameters
    ----------
    points : ndarray of shape (n, 3)

    Returns
    -------
    direction : ndarray of shape (3,)
        Unit direction ``q`` (dominant right singular vector of the centred
        points; its sign is arbitrary).
    moment : ndarray of shape (3,)
        ``m = X̄ × q``.
    centroid : ndarray of shape (3,)
        Mean of the points ``X̄``.
    """
    centroid = points.mean(axis=0)
    direction = np.linalg.svd(points - centroid, full_matrices=False)[2][0]
    return direction, np.cross(centroid, direction), centroid


def line_point(direction, moment):
    """Point of the Plücker line closest to the origin, ``q × m``."""
    return np.cross(direction, moment)
