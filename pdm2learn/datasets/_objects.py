"""Contour scans of the validation block and household objects (paper §V-D/E)."""

import numpy as np
from sklearn.utils import Bunch, check_random_state

from pdm2learn.simulation import (
    OBJECTS,
    CalibrationRig,
    VirtualScanner,
    VirtualSensor,
    object_contour,
)

__all__ = ["OBJECTS", "make_object_scan"]


def make_object_scan(
    name="aluminium_block",
    n_angles=120,
    standoff=10.0,
    rig=None,
    fs=10e6,
    random_state=None,
    **sensor_params,
) -> Bunch:
    """Simulate a turntable contour scan of one object.

    The sensor stays at one height and tracks the surface in Y at
    ``standoff`` while the turntable turns through a full revolution.

    Parameters
    ----------
    name : str, default="aluminium_block"
        One of ``OBJECTS``: ``"aluminium_block"`` (the validation block),
        ``"steel_bottle"``, ``"glass_bottle"``, ``"plastic_box"``,
        ``"paper_box"``, ``"apple"``, ``"black_foam"``.
    n_angles : int, default=120
        Turntable angles, evenly over 2π.
    standoff : float, default=10.0
        Distance in mm the tracking loop holds (the sensor's focus).
    rig : CalibrationRig or None, default=None
        Holds the hidden ``v``, ``n``, ``X_R`` (the same scanner as
        :func:`make_calibration` by default).
    fs : float, default=10e6
        Sampling rate in Hz.
    random_state : int, RandomState instance or None, default=None
    **sensor_params
        Other :class:`~pdm2learn.simulation.VirtualSensor` parameters.

    Returns
    -------
    data : Bunch
        ``waveforms``, ``shots`` (``theta`` rad, ``sx``, ``sy``, ``sz`` mm,
        ``slice``), ``fs``, ``contour`` (the ground-truth cross-section
        polygon in mm, as measured with a caliper), ``objects``, ``distance``
        (true beam distances, mm, ``inf`` on a miss: for scoring), ``truth``
        and ``DESCR``.
    """
    if name not in OBJECTS:
        raise ValueError(f"Unknown object {name!r}; choose from {', '.join(OBJECTS)}.")
    shapes, height = OBJECTS[name]
    rig = CalibrationRig() if rig is None else rig
    truth = rig.truth
    rng = check_random_state(random_state)
    scanner = VirtualScanner(
        shapes, truth["v"], truth["n"], truth["center"],
        sensor=VirtualSensor(fs=fs, **sensor_params),
    )  # fmt: skip
    angles = np.linspace(0, 2 * np.pi, int(n_angles), endpoint=False)
    shots = scanner.follow(angles, height + truth["center"][2], standoff=standoff)
    shots["kind"], shots["slice"] = "object", 0
    waveforms, distance = scanner.scan(shots, random_state=rng)
    return Bunch(
        waveforms=waveforms,
        shots=shots,
        fs=float(fs),
        contour=object_contour(shapes[0], height),
        objects=shapes,
        distance=distance,
        truth=truth,
        DESCR=f"Simulated turntable contour scan of {name}: {len(shots)} shots.",
    )
