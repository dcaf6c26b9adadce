"""The objects the paper scans on the turntable, and their true cross-sections."""

import numpy as np

from pdm2learn.simulation._scene import Box, Cylinder, Sphere

__all__ = ["OBJECTS", "object_contour"]

# Shapes in the object frame (mm) and the scan height above the turntable.
# Which modality responds follows from each material in the catalogue.
OBJECTS = {
    "aluminium_block": ([Box((1.5, -1.0, 20.0), (40.0, 25.0, 40.0), "aluminium_block",
                             yaw=0.2)], 20.0),
    "steel_bottle": ([Cylinder((0.0, 0.0, 0.0), 35.0, 250.0, "steel")], 100.0),
    "glass_bottle": ([Cylinder((1.0, 0.0, 0.0), 40.0, 220.0, "glass_bottle")], 90.0),
    "plastic_box": ([Box((0.0, 0.0, 30.0), (60.0, 45.0, 60.0), "polypropylene",
                         yaw=0.1)], 30.0),
    "paper_box": ([Box((0.0, 0.0, 95.0), (70.0, 45.0, 190.0), "paperboard")], 95.0),
    "apple": ([Sphere((0.0, 0.0, 40.0), 40.0, "apple")], 40.0),
    "black_foam": ([Box((0.0, 0.0, 25.0), (60.0, 40.0, 50.0), "black_foam")], 25.0),
}  # fmt: skip


def object_contour(shape, height) -> np.ndarray:
    """Ground-truth cross-section of a shape at ``height`` as a closed polygon.

    Parameters
    ----------
    shape : Box, Cylinder or Sphere
    height : float
        Height in mm above the turntable (object frame ``z``).

    Returns
    -------
    polygon : ndarray of shape (n_vertices, 2)
        Vertices in the object frame in mm (a box's 4 corners; 720 points on
        a circle).
    """
    if isinstance(shape, Box):
        hx, hy = 0.5 * shape.size[0], 0.5 * shape.size[1]
        corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = np.cos(shape.yaw), np.sin(shape.yaw)
        return corners @ np.array([[c, s], [-s, c]]) + shape.center[:2]
    radius = shape.radius
    if isinstance(shape, Sphere):
        radius = np.sqrt(shape.radius**2 - (height - shape.center[2]) ** 2)
    phi = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    return np.column_stack([np.cos(phi), np.sin(phi)]) * radius + shape.center[:2]
