"""Scans as ROS 2 bags (rosbag2, MCAP storage) and back (docs/interop.md)."""

import json
import shutil
from pathlib import Path

import numpy as np
from sklearn.utils import Bunch

from pdm2learn.interop._clock import TriggerClock
from pdm2learn.interop._derived import Derivation
from pdm2learn.interop._ros_messages import (
    RosMessages,
    column_dtype,
    msgdef,
    require_rosbags,
    typestore,
)
from pdm2learn.interop._topics import TOPICS

__all__ = ["export_rosbag", "load_rosbag"]

_BLOCK = 256  # shots read, ranged and written at a time


def export_rosbag(
    scan, out, ranging=None, calibration=None, classifier=None
) -> Bunch:
    """Write a scan as a ROS 2 bag (rosbag2, MCAP storage, ROS 2 Jazzy messages).

    Every shot becomes its messages on the topics of docs/interop.md, stamped
    with its trigger time on the host clock (:class:`TriggerClock`), which is
    also the bag's log time: the shot's row (``/pdm2/shot``), its waveform in
    volts (``/pdm2/waveform``), the stage and turntable as joints
    (``/joint_states``) and frames (``/tf``), and — given the models — its
    distances (``/pdm2/range/oa``, ``/pdm2/range/us``), its object-frame
    points (``/pdm2/points``) and its predicted material (``/pdm2/material``).
    The scan's metadata goes first on ``/pdm2/scan``. :func:`load_rosbag`
    reads the scan back.

    Parameters
    ----------
    scan : str, Path or Bunch
        A scan file or ``load_scan(path)``.
    out : str or Path
        The bag to create: a folder holding ``metadata.yaml`` and one
        ``.mcap`` file. It must not exist.
    ranging, calibration, classifier : model, path or None
        The fitted ranging pipeline, calibration and material classifier,
        or their files (see :class:`~pdm2learn.interop.Derivation`).
        Without a ranging the distances are the shot table's ``d_oa`` /
        ``d_us`` columns, if it has them.

    Returns
    -------
    summary : Bunch
        ``path`` (the bag folder), ``n_shots`` and ``counts`` (messages per
        topic).
    """
    from pdm2learn.workflow._scans import as_scan

    rosbag2 = require_rosbags().rosbag2
    scan = as_scan(scan)
    out = Path(out)
    shots = scan.shots.reset_index(drop=True)
    missing = [c for c in ("t_trigger", "t_host", "sx", "sy", "sz", "theta")
               if c not in shots.columns]  # fmt: skip
    if missing or "attrs" not in scan:
        raise ValueError(
            "A bag needs a recorded scan: its shot table's t_trigger, t_host and "
            f"pose{' (missing: ' + ', '.join(missing) + ')' if missing else ''} "
            "and its file's metadata; pass a scan file or load_scan(path)."
        )
    if out.exists():
        raise FileExistsError(f"{out} exists; choose a new folder for the bag.")
    derivation = Derivation(ranging, calibration, classifier)
    derivation.check(float(scan.fs))
    messages = RosMessages(scan.attrs.get("waveform_scale", 1.0), derivation)
    stamps = TriggerClock.stamps(shots["t_trigger"], shots["t_host"])
    writer = rosbag2.Writer(out, version=9, storage_plugin=rosbag2.StoragePlugin.MCAP)
    writer.open()
    try:
        counts = _write(writer, scan, shots, stamps, messages, derivation)
    except BaseException:
        # A bag cut short would look whole to its readers: none is left.
        writer.close()
        shutil.rmtree(out, ignore_errors=True)
        raise
    writer.close()
    return Bunch(path=out, n_shots=len(shots), counts=counts)


def _write(writer, scan, shots, stamps, messages, derivation):
    """Write every message of the scan; the message count per topic."""
    connections, counts = {}, {}

    def write(pairs, stamp):
        for topic, message in pairs:
            if topic not in connections:
                connections[topic] = _connection(writer, topic)
            writer.write(connections[topic], int(stamp), messages.serialize(message))
            counts[topic] = counts.get(topic, 0) + 1

    columns = {c: column_dtype(shots[c]) for c in shots.columns}
    if len(shots):
        write(messages.scan(scan.attrs, columns, scan.get("lost_frames", [])),
              stamps[0])  # fmt: skip
    for start in range(0, len(shots), _BLOCK):
        block = shots.iloc[start : start + _BLOCK]
        volts = np.asarray(scan.waveforms[start : start + len(block)], dtype=float)
        derived = derivation.apply(block, volts)
        codes = np.rint(volts / messages.waveform_scale).astype(np.int16)
        for i, row in enumerate(block.to_dict("records")):
            write(messages.shot(
                row, codes[i], stamps[start + i],
                distances=None if derived.distances is None
                else derived.distances.iloc[i].to_dict(),
                points=None if derived.points is None
                else derived.points[derived.points["row"] == i],
                material=None if derived.material is None else derived.material[i],
            ), stamps[start + i])  # fmt: skip
    return counts


def _connection(writer, topic):
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

    msgtype = TOPICS[topic][0]
    text, digest = msgdef(msgtype)
    qos = ()
    if topic == "/pdm2/scan":  # latched: a late subscriber of a replay gets it
        zero = QosTime(0, 0)  # rosbag2's "unspecified", i.e. the default
        qos = [Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE,
                   QosDurability.TRANSIENT_LOCAL, zero, zero,
                   QosLiveliness.AUTOMATIC, zero, False)]  # fmt: skip
    return writer.add_connection(topic, msgtype, msgdef=text, rihs01=digest,
                                 offered_qos_profiles=qos)  # fmt: skip


def load_rosbag(path) -> Bunch:
    """Read a bag written by :func:`export_rosbag` back as a scan.

    Parameters
    ----------
    path : str or Path
        The bag folder.

    Returns
    -------
    data : Bunch
        As :func:`~pdm2learn.datasets.load_scan` returns it (without
        ``file`` and ``integrity``): ``shots`` (the shot table, exactly as
        exported), ``waveforms`` (``ScanWaveforms`` over the ADC codes,
        read in volts), every shot-table column as a key, ``lost_frames``,
        ``time``, ``attrs`` with ``fs``, ``plan`` … also as keys, and
        ``DESCR``.
    """
    from pdm2learn.datasets._scan import ScanWaveforms, shot_table

    rosbag2 = require_rosbags().rosbag2
    path = Path(path)
    store = typestore()
    if not path.exists():
        raise FileNotFoundError(f"no bag at {path}; give the folder pdm2 export wrote.")
    try:
        reader = rosbag2.Reader(path)
    except (rosbag2.ReaderError, FileNotFoundError) as exc:  # no metadata.yaml …
        raise ValueError(f"{path} is not a readable ROS 2 bag ({exc}).") from None
    with reader:
        by_topic = {c.topic: c for c in reader.connections}
        needed = ["/pdm2/scan", "/pdm2/shot", "/pdm2/waveform"]
        if any(topic not in by_topic for topic in needed):
            raise ValueError(
                f"{path} has no {', '.join(t for t in needed if t not in by_topic)} "
                "topic: it was not written by pdm2 export (export_rosbag)."
            )

        def read(topic):
            connection = by_topic[topic]
            return [store.deserialize_cdr(raw, connection.msgtype)
                    for _, _, raw in reader.messages(connections=[connection])]

        info = json.loads(read("/pdm2/scan")[0].data)
        rows = [json.loads(m.data) for m in read("/pdm2/shot")]
        volts = [m.data for m in read("/pdm2/waveform")]
    attrs = info["attrs"]
    scale = float(attrs.get("waveform_scale", 1.0))
    n_samples = len(volts[0]) if volts else int(attrs.get("n_samples", 0))
    codes = np.rint(np.asarray(volts, dtype=float).reshape(-1, n_samples) / scale)
    columns = {}
    for name, dtype in info["columns"].items():
        values = [row[name] for row in rows]
        if dtype == "str":
            columns[name] = np.asarray(values, dtype=str)
        else:  # null is how JSON holds NaN
            kind = np.dtype(dtype)
            values = [np.nan if v is None else v for v in values]
            columns[name] = np.asarray(values, dtype=float if kind.kind == "f"
                                       else kind).astype(kind)  # fmt: skip
    data = Bunch(attrs=attrs)
    for key, value in attrs.items():
        data.setdefault(key, value)
    data.update(columns)
    data.shots = shot_table(columns)
    data.waveforms = ScanWaveforms(codes.astype(np.int16), scale)
    data.lost_frames = np.asarray(info["lost_frames"], dtype="u4")
    fs = attrs.get("fs")
    if fs:
        data.time = np.arange(n_samples) / fs
    rate = f" at {fs:g} Hz" if fs else ""
    data.DESCR = (f"PDM² scan from the bag {path.name}: {len(rows)} shots of "
                  f"{n_samples} samples{rate}.")  # fmt: skip
    return data
