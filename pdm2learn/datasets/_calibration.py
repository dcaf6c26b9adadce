"""Calibration-rig scans (paper §IV-D, §V-D) on the virtual sensor."""

import numpy as np
from sklearn.utils import Bunch, check_random_state

from pdm2learn._layout import THETA_STD
from pdm2learn.simulation import VirtualSensor
from pdm2learn.simulation._rig import CalibrationRig, filament_waveforms

__all__ = ["make_calibration"]


def make_calibration(
    mode="waveforms",
    tip_depths=(7.0, 7.5, 12.5, 13.0),
    angles=(0.0, np.pi),
    edge_rows=7,
    edge_height=5.0,
    stage_std=None,
    depth_std=0.015,
    theta_std=THETA_STD,
    rig=None,
    fs=10e6,
    random_state=None,
    **sensor_params,
) -> Bunch:
    """Simulate a calibration run of the pencil-lead rig.

    Tip frames (horizontal filament, tip toward the sensor) at ``tip_depths``
    and edge frames (vertical filament) at the turntable ``angles``, as in the
    paper: by default 4 tip frames over a 6 mm depth span and two edge frames
    θ = π apart with 7 rows each. The tip depths sit at the ends of the span
    because the beam-direction error scales as σ_S / √Σ(d − d̄)².

    Parameters
    ----------
    mode : {"waveforms", "centers"}, default="waveforms"
        ``"waveforms"``: every raster shot is simulated by the virtual sensor,
        to be run through the ranging pipeline,
        :func:`~pdm2learn.calibration.raw_points` and
        :func:`~pdm2learn.calibration.center_points`. ``"centers"``: centre
        points are drawn directly with the per-centre-point noise (fast, for
        Monte-Carlo studies).
    tip_depths : sequence of float, default=(7.0, 7.5, 12.5, 13.0)
        Nominal depths of the tip frames in mm.
    angles : sequence of float, default=(0.0, π)
        Turntable readings of the edge frames in rad.
    edge_rows : int, default=7
        Raster rows (centre points) per edge frame, 1 mm apart.
    edge_height : float, default=5.0
        Height in mm above the gauge plane ``z = 0`` of the middle edge row.
        The axis is measured there; at a height ``h`` away from it its
        position error grows by ``h`` times the error of ``n``, so calibrate
        near the height the objects are scanned at (docs/calibration.md).
    stage_std : float or None, default=None
        Stage noise in mm: per centre point in ``"centers"`` mode (``None`` →
        0.01), per raw shot in ``"waveforms"`` mode (``None`` → 0.02).
    depth_std : float, default=0.015
        Depth noise of a centre point in mm (``"centers"`` mode; in
        ``"waveforms"`` mode the depth noise comes from the sensor).
    theta_std : float, default=8.73e-4
        Turntable angle noise in rad (0.05°).
    rig : CalibrationRig or None, default=None
        The rig with its hidden geometry; ``None`` uses the paper's Table I.
    fs : float, default=10e6
        Sampling rate in Hz.
    random_state : int, RandomState instance or None, default=None
    **sensor_params
        Other :class:`~pdm2learn.simulation.VirtualSensor` parameters.

    Returns
    -------
    data : Bunch
        ``"centers"``: ``points`` (the centre-point table). ``"waveforms"``:
        ``waveforms`` (n_shots, n_timepoints), ``shots`` (table of ``frame``,
        ``kind``, ``row``, ``theta``, ``sx``, ``sy``, ``sz``: what the rig
        reports), ``fs``, ``sensor``. Both: ``truth`` (hidden ``v``, ``n``,
        ``center`` in the gauge z = 0, ``tip``, ``filament_radius``: for
        scoring only), ``rig`` and ``DESCR``.

    Examples
    --------
    >>> from pdm2learn.datasets import make_calibration
    >>> data = make_calibration(mode="centers", random_state=0)
    >>> data.points["kind"].value_counts().to_dict()
    {'edge': 14, 'tip': 4}
    """
    rig = CalibrationRig() if rig is None else rig
    rng = check_random_state(random_state)
    layout = {
        "tip_depths": tip_depths,
        "angles": angles,
        "edge_rows": edge_rows,
        "edge_height": edge_height,
    }
    if mode == "centers":
        points = rig.centers(
            **layout,
            stage_std=0.01 if stage_std is None else stage_std,
            depth_std=depth_std,
            theta_std=theta_std,
            random_state=rng,
        )
        return Bunch(
            points=points,
            truth=rig.truth,
            rig=rig,
            DESCR=(
                f"Centre points of a simulated calibration run: {len(tip_depths)} "
                f"tip frames, {len(angles)} edge frames of {edge_rows} rows."
            ),
        )
    if mode != "waveforms":
        raise ValueError(f"mode must be 'waveforms' or 'centers', got {mode!r}.")
    shots = rig.plan(**layout)
    distance, amplitude = rig.shoot(
        shots,
        stage_std=0.02 if stage_std is None else stage_std,
        theta_std=theta_std,
        random_state=rng,
    )
    sensor = VirtualSensor(fs=fs, **sensor_params)
    waveforms = filament_waveforms(
        sensor, distance, amplitude, rig.filament_radius, rng
    )
    return Bunch(
        waveforms=waveforms,
        shots=shots,
        fs=float(fs),
        sensor=sensor,
        truth=rig.truth,
        rig=rig,
        DESCR=(
            f"Simulated calibration run of a graphite-filament rig: {len(shots)} "
            f"shots in {shots['frame'].nunique()} frames, fs={fs:g} Hz."
        ),
    )
