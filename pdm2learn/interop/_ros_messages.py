"""Shots as ROS 2 messages (rosbags' typestore, CDR), for bags and the live view."""

import json
import math
from functools import cache

import numpy as np
from scipy.spatial.transform import Rotation

from pdm2learn.interop._topics import FRAMES, JOINTS, MODALITIES

__all__ = ["RosMessages", "column_dtype", "plain_json", "require_rosbags", "typestore"]

DISTRO = "ROS2_JAZZY"  # message definitions of ROS 2 Jazzy (Range has `variance`)


def require_rosbags():
    """Import rosbags, or say how to install it (the ``ros`` extra)."""
    try:
        import rosbags.rosbag2
        import rosbags.typesys
    except ImportError:
        raise ImportError(
            "ROS 2 bags and messages need the rosbags package: "
            "pip install 'pdm2learn[ros]'."
        ) from None
    return rosbags


@cache
def typestore():
    """The rosbags typestore of the ROS 2 distribution the messages follow."""
    typesys = require_rosbags().typesys
    return typesys.get_typestore(getattr(typesys.Stores, DISTRO))


def msgdef(msgtype):
    """The ``ros2msg`` definition text of ``msgtype`` and its RIHS01 hash."""
    store = typestore()
    return store.generate_msgdef(msgtype, ros_version=2)[0], store.hash_rihs01(msgtype)


def column_dtype(values):
    """A shot-table column's dtype as ``/pdm2/scan`` records it (text: "str")."""
    dtype = np.asarray(values).dtype
    return "str" if dtype.kind in "UO" else dtype.str


def plain_json(value):
    """``value`` as strict JSON: numpy as Python, non-finite floats as null."""
    return json.dumps(_plain(value), allow_nan=False)


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class RosMessages:
    """Builds the messages of a scan, topic by topic (docs/interop.md).

    Parameters
    ----------
    waveform_scale : float
        Volts per ADC code (the scan's ``waveform_scale``).
    derivation : Derivation
        The ranging (its working range and modality variances go into the
        ``Range`` messages) and the calibration (beam direction, turntable
        frame).
    """

    def __init__(self, waveform_scale, derivation):
        self.waveform_scale = float(waveform_scale)
        self.derivation = derivation
        store = typestore()
        self.types = store.types
        calibration = derivation.calibration
        self._beam = _quaternion(_beam_axes(calibration.v_)) if calibration else None
        self._range = _range_settings(derivation.ranging)

    def serialize(self, message):
        """CDR bytes of ``message``."""
        return bytes(typestore().serialize_cdr(message, message.__msgtype__))

    def scan(self, attrs, columns, lost_frames):
        """The ``/pdm2/scan`` message: the scan's metadata as JSON.

        ``attrs`` are the scan file's attributes, ``columns`` the shot table's
        dtypes (``{name: dtype.str}``, ``"str"`` for text) and
        ``lost_frames`` the sequence numbers lost on the link.
        """
        record = {"attrs": attrs, "columns": columns,
                  "lost_frames": list(lost_frames)}  # fmt: skip
        return [("/pdm2/scan", self._string(plain_json(record)))]

    def shot(self, row, codes, stamp, distances=None, points=None, material=None):
        """The messages of one shot, as ``(topic, message)`` pairs.

        Parameters
        ----------
        row : dict
            The shot's row of the shot table.
        codes : ndarray of int16
            Its waveform in ADC codes.
        stamp : int
            Its time, Unix ns (:class:`~pdm2learn.interop._clock.TriggerClock`).
        distances : dict or None
            ``{"d_oa": mm, "d_us": mm}`` (NaN: no echo).
        points : pandas.DataFrame or None
            Its object-frame points: ``modality``, ``x``, ``y``, ``z`` in mm.
        material : str or None
            The predicted material; "" or None publishes nothing.
        """
        t = self.types
        sec, nanosec = divmod(int(stamp), 1_000_000_000)
        time = t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)

        def header(frame):
            return t["std_msgs/msg/Header"](stamp=time, frame_id=FRAMES[frame])

        position = np.array([row["sx"], row["sy"], row["sz"]], dtype=float)
        out = [("/pdm2/shot", self._string(plain_json(row)))]
        out.append(("/pdm2/waveform", self._waveform(codes)))
        out.append(("/joint_states", t["sensor_msgs/msg/JointState"](
            header=header("stage"), name=list(JOINTS),
            position=np.array([*position / 1e3, float(row["theta"])]),
            velocity=np.empty(0), effort=np.empty(0),
        )))  # fmt: skip
        out.append(("/tf", t["tf2_msgs/msg/TFMessage"](
            transforms=self._transforms(header, position, float(row["theta"])))))
        for m in MODALITIES:
            if distances is not None and f"d_{m}" in distances:
                out.append((f"/pdm2/range/{m}",
                            self._range_message(header("sensor"), m,
                                                distances[f"d_{m}"])))  # fmt: skip
        if points is not None and len(points):
            out.append(("/pdm2/points", self._cloud(header("object"), points)))
        if material:
            out.append(("/pdm2/material", self._string(str(material))))
        return out

    def _string(self, text):
        return self.types["std_msgs/msg/String"](data=text)

    def _waveform(self, codes):
        t = self.types
        n = len(codes)
        layout = t["std_msgs/msg/MultiArrayLayout"](
            dim=[t["std_msgs/msg/MultiArrayDimension"](label="sample", size=n,
                                                       stride=n)],
            data_offset=0,
        )  # fmt: skip
        volts = np.asarray(codes, dtype=np.float32) * np.float32(self.waveform_scale)
        return t["std_msgs/msg/Float32MultiArray"](layout=layout, data=volts)

    def _transforms(self, header, position, theta):
        beam = (0.0, 0.0, 0.0, 1.0) if self._beam is None else self._beam
        transforms = [self._transform(header("stage"), "sensor", position / 1e3, beam)]
        calibration = self.derivation.calibration
        if calibration is not None:
            from pdm2learn.calibration._geometry import object_basis, rotation

            axes = rotation(calibration.n_, theta) @ object_basis(calibration.n_)
            transforms.append(self._transform(header("stage"), "object",
                                              calibration.center_ / 1e3,
                                              _quaternion(axes)))  # fmt: skip
        return transforms

    def _transform(self, header, child, translation, quaternion):
        t = self.types
        x, y, z = (float(v) for v in translation)
        qx, qy, qz, qw = (float(v) for v in quaternion)
        return t["geometry_msgs/msg/TransformStamped"](
            header=header, child_frame_id=FRAMES[child],
            transform=t["geometry_msgs/msg/Transform"](
                translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=z),
                rotation=t["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
        )  # fmt: skip

    def _range_message(self, header, modality, distance):
        Range = self.types["sensor_msgs/msg/Range"]
        near, far, variance = self._range[modality]
        distance = float(distance)
        # REP 117: +Inf is "no return within the range".
        reading = distance / 1e3 if math.isfinite(distance) else math.inf
        return Range(
            header=header, radiation_type=Range.ULTRASOUND,
            field_of_view=field_of_view(), min_range=near, max_range=far,
            range=reading, variance=variance,
        )  # fmt: skip

    def _cloud(self, header, points):
        t = self.types
        Field = t["sensor_msgs/msg/PointField"]
        cloud = np.zeros(len(points), dtype=CLOUD_DTYPE)
        for axis in "xyz":
            cloud[axis] = points[axis].to_numpy(float) / 1e3
        cloud["modality"] = [MODALITIES.index(m) for m in points["modality"]]
        fields = [Field(name=name, offset=CLOUD_DTYPE.fields[name][1],
                        datatype=Field.UINT8 if name == "modality" else Field.FLOAT32,
                        count=1) for name in ("x", "y", "z", "modality")]  # fmt: skip
        return t["sensor_msgs/msg/PointCloud2"](
            header=header, height=1, width=len(cloud), fields=fields,
            is_bigendian=False, point_step=CLOUD_DTYPE.itemsize,
            row_step=CLOUD_DTYPE.itemsize * len(cloud),
            data=cloud.view(np.uint8), is_dense=True,
        )  # fmt: skip


# x, y, z in m (object frame), modality 0 = OA, 1 = US; padded to 16 bytes.
CLOUD_DTYPE = np.dtype({"names": ["x", "y", "z", "modality"],
                        "formats": ["<f4", "<f4", "<f4", "u1"],
                        "offsets": [0, 4, 8, 12], "itemsize": 16})  # fmt: skip


@cache
def field_of_view():
    """Full angle in rad of the sensor's focused cone, from the focus to the
    rim of the receive aperture (FocusedAperture's nominal geometry: a cap of
    4.5 mm radius whose every point is one focal length, 10 mm, from the
    focus)."""
    from pdm2learn.simulation import FocusedAperture

    aperture = FocusedAperture()
    return 2.0 * math.asin(aperture.receive_outer_radius / aperture.focal_length)


def _range_settings(ranging):
    """Per modality: min and max range (m) and variance (m²) of the ranging."""
    names = list(ranging.get_feature_names_out()) if ranging is not None else []
    window = getattr(_step(ranging, "tof"), "working_range_", None)
    variances = getattr(_step(ranging, "fusion"), "variances_", None)
    settings = {}
    for m in MODALITIES:
        near, far = (0.0, math.inf) if window is None else (window[0] / 1e3,
                                                             window[1] / 1e3)
        variance = 0.0  # the message's "unknown"
        if variances is not None and f"d_{m}" in names:
            value = float(variances[names.index(f"d_{m}")])
            variance = value / 1e6 if math.isfinite(value) else 0.0
        settings[m] = (near, far, variance)
    return settings


def _step(pipeline, name):
    steps = getattr(pipeline, "named_steps", {})
    return steps[name] if name in steps else None


def _beam_axes(v):
    """Sensor axes in the stage frame: x along the beam, z as near up as it can."""
    x = np.asarray(v, dtype=float) / np.linalg.norm(v)
    up = np.array([0.0, 0.0, 1.0])
    z = up - (up @ x) * x
    z /= np.linalg.norm(z)
    return np.column_stack([x, np.cross(z, x), z])


def _quaternion(axes):
    """``(x, y, z, w)`` of the rotation whose matrix has columns ``axes``."""
    return Rotation.from_matrix(axes).as_quat()
