"""Scan plans: the poses (mm) and turntable angles (rad) a scan visits.

The class methods build the plans of the paper's experiments (``ranging``,
``materials``, ``calibration``, ``object``, ``wire``, ``angle``); their
default positions are the default rig layout (``pdm2learn._layout``: the
emulated and virtual rigs). On a real rig, give your own positions from a
preview scan; the beam is taken to point along +y until it is calibrated.
"""

import json
from typing import Self

import numpy as np

from pdm2learn import _layout

__all__ = ["ScanPlan"]

KINDS = ("ranging", "material", "tip", "edge", "object", "wire", "angle", "scan")
LABEL_BYTES = 64  # the scan file's label column
PLANS = ("ranging", "materials", "calibration", "object", "wire", "angle")
_CX, _CY, _CZ = _layout.CENTER
_TIP = tuple(c + t for c, t in zip(_layout.CENTER, _layout.TIP, strict=True))
_EDGE = (_CX + _layout.EDGE_OFFSET[0], _CY + _layout.EDGE_OFFSET[1])


def _grid(n, step):
    """``n`` offsets ``step`` apart, centred on 0."""
    return (np.arange(int(n)) - (int(n) - 1) / 2) * float(step)


class ScanPlan:
    """An ordered list of scan points.

    Each point is a stage target ``(x, y, z)`` in mm, a turntable angle in rad
    and its bookkeeping in the shot table (``docs/shots.md``): the ``kind`` of
    shot, the calibration ``frame``, the raster ``row`` within a frame, the
    object ``slice`` (height index), the nominal target ``distance`` in mm
    (the labels of a ranging sweep; NaN if unknown) and the target's
    ``label`` (material records). Build plans with the class methods; a plan
    round-trips through :meth:`to_json` / :meth:`from_json` (it is stored in
    every scan file).

    Parameters
    ----------
    targets : array-like of shape (n, 3)
        Stage positions in mm.
    angles : array-like of shape (n,) or None
        Turntable angles in rad (default 0).
    frames, rows, slices : array-like of int, shape (n,), or None
        Calibration frame, raster row and object slice of each point
        (default 0).
    kinds : sequence of str or None
        Kind of each point, from ``KINDS`` (default ``"scan"``).
    distances : array-like of shape (n,) or None
        Nominal target distance of each point in mm (default NaN: unknown).
    labels : sequence of str or None
        Target label of each point (default ``""``).
    name : str, default="scan"
    """

    def __init__(
        self, targets, angles=None, frames=None, kinds=None, name="scan", *,
        rows=None, slices=None, distances=None, labels=None,
    ):  # fmt: skip
        targets = np.asarray(targets, dtype=float)
        if targets.ndim != 2 or targets.shape[1] != 3 or len(targets) == 0:
            raise ValueError(
                f"targets must have shape (n, 3) in mm with n >= 1, got "
                f"{targets.shape}."
            )
        if not np.all(np.isfinite(targets)):
            raise ValueError("targets must be finite positions in mm.")
        n = len(targets)

        def column(values, default, dtype):
            if values is None:
                return np.full(n, default, dtype=dtype)
            return np.asarray(values, dtype=dtype)

        angles = column(angles, 0.0, float)
        frames, rows, slices = (column(v, 0, int) for v in (frames, rows, slices))
        distances = column(distances, np.nan, float)
        kinds = ["scan"] * n if kinds is None else [str(k) for k in kinds]
        labels = [""] * n if labels is None else [str(k) for k in labels]
        arrays = (angles, frames, rows, slices, distances)
        if any(a.shape != (n,) for a in arrays) or len(kinds) != n or len(labels) != n:
            raise ValueError(
                "angles, frames, rows, slices, distances, kinds and labels need "
                f"one entry per target ({n})."
            )
        if not np.all(np.isfinite(angles)):
            raise ValueError("angles must be finite, in rad.")
        if bad := sorted(set(kinds) - set(KINDS)):
            raise ValueError(f"kinds must be from {KINDS}, got {bad}.")
        if long := sorted({x for x in labels if len(x.encode()) > LABEL_BYTES}):
            raise ValueError(
                f"labels are stored in at most {LABEL_BYTES} bytes (UTF-8); "
                f"shorten {long[:3]}."
            )
        self.targets = targets
        self.angles = angles
        self.frames = frames
        self.rows = rows
        self.slices = slices
        self.distances = distances
        self.kinds = kinds
        self.labels = labels
        self.name = str(name)

    def __len__(self):
        return len(self.targets)

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, {len(self)} points)"

    def __eq__(self, other):
        return isinstance(other, ScanPlan) and self.to_json() == other.to_json()

    def point(self, i) -> dict:
        """The shot-table columns of plan point ``i`` (docs/shots.md)."""
        x, y, z = self.targets[i]
        return {
            "kind": self.kinds[i], "frame": int(self.frames[i]),
            "row": int(self.rows[i]), "slice": int(self.slices[i]),
            "target_sx": float(x), "target_sy": float(y), "target_sz": float(z),
            "target_theta": float(self.angles[i]),
            "distance": float(self.distances[i]), "label": self.labels[i],
        }  # fmt: skip

    # -- general plans ------------------------------------------------------------

    @classmethod
    def raster(cls, x, z, y, angle=0.0, name="raster") -> Self:
        """X–Z raster at fixed ``y``: serpentine over ``x`` for each ``z``.

        Parameters
        ----------
        x, z : array-like of float
            Grid coordinates in mm; each ``z`` is one ``row``.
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
        return cls(targets, np.full(len(targets), angle), name=name,
                   rows=np.repeat(np.arange(z.size), x.size))  # fmt: skip

    @classmethod
    def rotary(cls, angles, z, x, y, name="rotary") -> Self:
        """Object scan at a fixed stage x and y: each height turns through ``angles``.

        Parameters
        ----------
        angles : array-like of float
            Turntable angles in rad.
        z : array-like of float
            Heights in mm; each one is a ``slice``.
        x, y : float
            Fixed stage x and y in mm.
        """
        angles, z = np.atleast_1d(angles).astype(float), np.atleast_1d(z).astype(float)
        zz, aa = np.meshgrid(z, angles, indexing="ij")
        n = zz.size
        targets = np.column_stack([np.full(n, x), np.full(n, y), zz.ravel()])
        slices = np.repeat(np.arange(z.size), angles.size)
        return cls(targets, aa.ravel(), kinds=["object"] * n, name=name,
                   slices=slices)  # fmt: skip

    # -- the paper's experiments ----------------------------------------------------

    @classmethod
    def ranging(cls, distances=None, *, face_y=_CY, x=_CX, z=_layout.FACE_HEIGHT,
                name="ranging") -> Self:  # fmt: skip
        """Distance sweep in front of a flat target (paper §V-B).

        The stage steps along y so that the target's front face (at stage
        ``y = face_y``, square to y) is ``distance`` mm ahead; the commanded
        distances are the labels the ranging pipeline is fitted on. The paper
        sweeps 6–18 mm in 0.5 mm steps (OA on an aluminium block, US on a
        1 mm glass slide, from 18 down to 6 mm).

        Parameters
        ----------
        distances : array-like of float or None
            Target distances in mm, in the order visited (default 6–18 mm by
            0.5 mm).
        face_y : float
            Stage y in mm at which the sensor would touch the front face.
        x, z : float
            Stage x and z in mm.
        """
        d = np.arange(6.0, 18.0 + 1e-9, 0.5) if distances is None else distances
        d = np.atleast_1d(np.asarray(d, dtype=float))
        if d.size == 0 or not np.all(np.isfinite(d) & (d > 0)):
            raise ValueError(
                "distances must be positive distances in mm, e.g. 6 to 18 by 0.5."
            )
        targets = np.column_stack([np.full(d.size, x), face_y - d, np.full(d.size, z)])
        return cls(targets, kinds=["ranging"] * d.size, distances=d, name=name)

    @classmethod
    def materials(cls, labels, records=40, *, distance=10.0, angles=None,
                  face_y=_CY - _layout.CAROUSEL_RADIUS, x=_CX,
                  z=_layout.FACE_HEIGHT, name="materials") -> Self:  # fmt: skip
        """Material records at the focus (paper §V-C): ``records`` per target.

        The targets stand on the turntable, one per sector; target ``k`` is
        turned to the sensor at ``angles[k]`` (default ``2πk/K``) and recorded
        ``records`` times at ``distance`` mm from its face. The labels name
        the targets (material, thickness) and become the class labels.

        Parameters
        ----------
        labels : sequence of str
            One label per target, in the order of their sectors.
        records : int, default=40
            Records per target.
        distance : float, default=10.0
            Distance in mm from the sensor to the targets' faces (the focus).
        angles : array-like of float or None
            Turntable angle in rad bringing each target to the sensor.
        face_y : float
            Stage y in mm at which the sensor would touch a target's face.
        x, z : float
            Stage x and z in mm.
        """
        labels = [str(label) for label in labels]
        if not labels or any(not label or label.split() != [label] for label in labels):
            raise ValueError(
                "labels must name each target with a non-empty word without "
                f"spaces (e.g. 'black_acrylic'), got {labels!r}."
            )
        if int(records) != records or records < 1:
            raise ValueError(f"records must be an integer >= 1, got {records!r}.")
        k = len(labels)
        angles = 2 * np.pi * np.arange(k) / k if angles is None else angles
        angles = np.asarray(angles, dtype=float)
        if angles.shape != (k,):
            raise ValueError(f"angles needs one angle per label ({k}), in rad.")
        records = int(records)
        n = k * records
        targets = np.tile([x, face_y - distance, z], (n, 1))
        return cls(targets, np.repeat(angles, records), kinds=["material"] * n,
                   distances=np.full(n, float(distance)),
                   labels=np.repeat(labels, records), name=name)  # fmt: skip

    @classmethod
    def calibration(
        cls, *, tip=_TIP, tip_depths=(7.0, 7.5, 12.5, 13.0),
        tip_span=2.4, tip_step=0.15, edge=_EDGE,
        edge_radius=0.25, edge_depth=10.0, edge_height=_layout.EDGE_HEIGHT, edge_rows=7,
        row_spacing=1.0, row_span=3.0, row_step=0.1, angles=(0.0, np.pi),
        center=(_CX, _CY), name="calibration",
    ) -> Self:  # fmt: skip
        """The calibration-rig protocol (paper §IV-D): tip frames, then edge frames.

        Tip frames (a horizontal pencil lead, tip toward the sensor): at each
        of ``tip_depths`` an X–Z raster ``tip_span`` mm wide with ``tip_step``
        spacing around where a +y beam would meet the tip, one ``row`` per
        height. Edge frames (a vertical lead): at each turntable angle, the
        stage stands ``edge_depth`` mm in front of the lead (turned about the
        nominal axis ``center``) and scans ``edge_rows`` rows ``row_spacing``
        apart around ``edge_height``, each ``row_span`` mm across the lead in
        ``row_step`` steps. The spans allow for a beam up to about 5° off +y;
        the tip depths sit at the ends of the 6 mm span because the beam
        direction's error falls with their spread.

        Parameters
        ----------
        tip : (x, y, z) in mm
            Where the tip is (from a preview scan).
        tip_depths : sequence of float
            Depths of the tip frames in mm.
        tip_span, tip_step : float
            Width and spacing in mm of the tip rasters.
        edge : (x, y) in mm
            Where the vertical lead's axis is at table angle 0.
        edge_radius : float
            Radius of the lead in mm (its front surface is ranged).
        edge_depth, edge_height : float
            Depth in mm of the edge frames, and the height in mm of their
            middle row (calibrate near the height objects are scanned at).
        edge_rows : int
            Rows per edge frame.
        row_spacing, row_span, row_step : float
            Row spacing, width and point spacing in mm.
        angles : sequence of float
            Turntable angles in rad of the edge frames (the paper: 0 and π).
        center : (x, y) in mm
            Nominal turntable axis.
        """
        targets, frames, rows, kinds, thetas = [], [], [], [], []

        def add(frame, row, kind, theta, points):
            targets.append(points)
            frames.extend([frame] * len(points))
            rows.extend([row] * len(points))
            kinds.extend([kind] * len(points))
            thetas.extend([theta] * len(points))

        n_tip = max(1, round(tip_span / tip_step) + 1)
        offsets = _grid(n_tip, tip_step)
        tip = np.asarray(tip, dtype=float)
        for frame, depth in enumerate(tip_depths):
            for row, dz in enumerate(offsets):
                xs = (offsets if row % 2 == 0 else offsets[::-1]) + tip[0]
                y, z = np.full(xs.size, tip[1] - depth), np.full(xs.size, tip[2] + dz)
                add(frame, row, "tip", 0.0, np.column_stack([xs, y, z]))
        heights = _grid(edge_rows, row_spacing) + edge_height
        across = _grid(max(1, round(row_span / row_step) + 1), row_step)
        center = np.asarray(center, dtype=float)
        for j, theta in enumerate(np.atleast_1d(angles).astype(float)):
            c, s = np.cos(theta), np.sin(theta)
            rx, ry = np.asarray(edge, dtype=float) - center
            ex, ey = center + np.array([c * rx - s * ry, s * rx + c * ry])
            y = ey - edge_radius - edge_depth
            for row, z in enumerate(heights):
                xs = (across if row % 2 == 0 else across[::-1]) + ex
                add(len(tip_depths) + j, row, "edge", theta, np.column_stack(
                    [xs, np.full(xs.size, y), np.full(xs.size, z)]
                ))  # fmt: skip
        return cls(np.concatenate(targets), thetas, frames, kinds, name=name,
                   rows=rows)  # fmt: skip

    @classmethod
    def object(cls, angles=None, heights=(20.0,), *, radius=35.0, standoff=10.0,
               center=(_CX, _CY), name="object") -> Self:  # fmt: skip
        """Contour scan (paper §V-E): at each height, a full turn of the table.

        The stage stands ``standoff`` mm in front of a surface ``radius`` mm
        from the nominal axis ``center`` (the object's nominal size: a round
        object stays in focus all the way round).

        Parameters
        ----------
        angles : array-like of float or None
            Turntable angles in rad (default 120 angles over a turn, 3° apart).
        heights : sequence of float
            Stage heights in mm; each one is a ``slice``.
        radius, standoff : float
            Nominal object radius and sensor standoff in mm.
        center : (x, y) in mm
            Nominal turntable axis.
        """
        if angles is None:
            angles = np.radians(np.arange(0.0, 360.0, 3.0))
        x, y = center[0], center[1] - radius - standoff
        plan = cls.rotary(angles, heights, x=x, y=y, name=name)
        plan.distances[:] = standoff
        return plan

    @classmethod
    def wire(cls, depths=(8.0, 10.0, 12.0), *, span=3.0, step=0.02,
             wire=(_CX, _CY), z=_layout.FACE_HEIGHT, name="wire") -> Self:  # fmt: skip
        """Line scans across a vertical wire (the lateral resolution, paper §V-A).

        At each depth, one ``row``: the stage crosses the wire in x over
        ``span`` mm in ``step`` steps, ``depth`` mm in front of it.

        Parameters
        ----------
        depths : sequence of float
            Distances in mm from the sensor to the wire's near surface.
        span, step : float
            Width and spacing of each line scan in mm.
        wire : (x, y) in mm
            Where the wire's near surface is.
        z : float
            Stage height in mm.
        """
        across = _grid(max(1, round(span / step) + 1), step) + wire[0]
        depths = np.atleast_1d(np.asarray(depths, dtype=float))
        n = across.size
        parts = [
            np.column_stack([across, np.full(n, wire[1] - d), np.full(n, z)])
            for d in depths
        ]
        return cls(np.concatenate(parts), kinds=["wire"] * (n * depths.size),
                   rows=np.repeat(np.arange(depths.size), n),
                   distances=np.repeat(depths, n), name=name)  # fmt: skip

    @classmethod
    def angle(cls, angles=None, distance=10.0, *, face_y=_CY, x=_CX,
              z=_layout.FACE_HEIGHT, name="angle") -> Self:  # fmt: skip
        """Surface-angle scan: the table turns a flat block under a fixed sensor.

        The block's front face contains the turntable axis, so turning the
        table tilts the surface about the point the beam meets.

        Parameters
        ----------
        angles : array-like of float or None
            Table angles in rad (default −30° to 30° by 2.5°).
        distance : float, default=10.0
            Distance in mm from the sensor to the face at the axis.
        face_y : float
            Stage y in mm at which the sensor would touch the face.
        x, z : float
            Stage x and z in mm.
        """
        if angles is None:
            angles = np.radians(np.arange(-30.0, 30.0 + 1e-9, 2.5))
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        n = angles.size
        targets = np.tile([x, face_y - distance, z], (n, 1))
        return cls(targets, angles, kinds=["angle"] * n,
                   distances=np.full(n, float(distance)), name=name)  # fmt: skip

    # -- storage -----------------------------------------------------------------------

    def to_json(self) -> str:
        """The plan as a JSON string (NaN distances as null)."""
        distances = [None if np.isnan(d) else float(d) for d in self.distances]
        return json.dumps(
            {
                "name": self.name,
                "targets": self.targets.tolist(),
                "angles": self.angles.tolist(),
                "frames": self.frames.tolist(),
                "rows": self.rows.tolist(),
                "slices": self.slices.tolist(),
                "kinds": self.kinds,
                "distances": distances,
                "labels": self.labels,
            }
        )

    @classmethod
    def from_json(cls, text) -> Self:
        """Inverse of :meth:`to_json` (also takes the decoded mapping)."""
        d = json.loads(text) if isinstance(text, str | bytes) else text
        distances = d.get("distances")
        if distances is not None:
            distances = [np.nan if v is None else v for v in distances]
        return cls(
            d["targets"], d["angles"], d["frames"], d["kinds"], d["name"],
            rows=d.get("rows"), slices=d.get("slices"), distances=distances,
            labels=d.get("labels"),
        )  # fmt: skip
