"""A running scan as a live stream for Foxglove (the Foxglove SDK's WebSocket
server)."""

import numpy as np
import pandas as pd

from pdm2learn.interop._clock import TriggerClock
from pdm2learn.interop._derived import Derivation
from pdm2learn.interop._ros_messages import RosMessages, column_dtype, msgdef
from pdm2learn.interop._topics import MODALITIES, TOPICS

__all__ = ["LiveView"]


class LiveView:
    """Serves the shots of a running scan to Foxglove, as they are recorded.

    A WebSocket server (the Foxglove SDK's, protocol ``foxglove.sdk.v1``)
    advertises the topics of the ROS 2 bags (docs/interop.md) with their
    ``ros2msg`` schemas and sends every shot's messages CDR-encoded, stamped
    with the shot's trigger time on the host clock: the layout that shows a
    bag shows the live scan. It is the scanner's per-shot listener::

        with LiveView(ranging="ranging.joblib") as live, VirtualRig() as rig:
            rig.acquire(plan, "scan.h5", on_shot=live)

    Parameters
    ----------
    port : int, default=8765
        TCP port (0: any free one, see ``url`` after :meth:`start`).
    host : str, default="127.0.0.1"
        Address to listen on (``0.0.0.0`` for other machines of the lab).
    ranging, calibration, classifier : model, path or None
        What derives the distances, points and materials
        (:class:`~pdm2learn.interop.Derivation`); their topics are
        advertised only when given.

    Attributes
    ----------
    url : str
        ``ws://HOST:PORT`` the server listens on (after :meth:`start`):
        Foxglove's "Open connection" → "Foxglove WebSocket" takes it.
    channels : dict
        ``{topic: foxglove.Channel}`` advertised.
    n_shots : int
        Shots published.
    """

    def __init__(self, port=8765, host="127.0.0.1", ranging=None, calibration=None,
                 classifier=None):  # fmt: skip
        self.port = port
        self.host = host
        self.ranging = ranging
        self.calibration = calibration
        self.classifier = classifier
        self._server = None

    def start(self) -> "LiveView":
        """Load the models, start the server and advertise the topics."""
        try:
            import foxglove
        except ImportError:
            raise ImportError(
                "The live view needs the Foxglove SDK: pip install 'pdm2learn[live]'."
            ) from None
        self._derivation = Derivation(self.ranging, self.calibration, self.classifier)
        self._context = foxglove.Context()
        self.channels = {}
        for topic in self._topics():
            msgtype = TOPICS[topic][0]
            schema = foxglove.Schema(name=msgtype, encoding="ros2msg",
                                     data=msgdef(msgtype)[0].encode())  # fmt: skip
            self.channels[topic] = foxglove.Channel(
                topic, schema=schema, message_encoding="cdr", context=self._context
            )
        # Started after the channels exist, so a client's first advertise has
        # them all.
        self._server = foxglove.start_server(
            name="pdm2learn", host=self.host, port=self.port, context=self._context
        )
        self.url = f"ws://{self.host}:{self._server.port}"
        self._messages, self._clock, self.n_shots = None, TriggerClock(), 0
        return self

    def _topics(self):
        derivation = self._derivation
        skip = set()
        if derivation.ranging is None:
            skip |= {f"/pdm2/range/{m}" for m in MODALITIES}
        if derivation.ranging is None or derivation.calibration is None:
            skip.add("/pdm2/points")
        if derivation.classifier is None:
            skip.add("/pdm2/material")
        return [topic for topic in TOPICS if topic not in skip]

    def __call__(self, shot, attrs):
        """Publish one shot: the scanner's ``on_shot(shot, attrs)`` listener."""
        self.publish(shot.record(), attrs)

    def publish(self, record, attrs) -> None:
        """Publish one shot given as its row of the shot table.

        Parameters
        ----------
        record : dict
            The shot table's columns and ``waveforms`` (ADC codes), as
            ``Shot.record()`` or :func:`follow_scan` give them.
        attrs : dict
            The scan file's metadata (``fs``, ``waveform_scale`` …).
        """
        if self._server is None:
            raise RuntimeError("LiveView is not started: call start() or use `with`.")
        record = dict(record)
        codes = np.asarray(record.pop("waveforms"))
        stamp = self._clock.stamp(record["t_trigger"], record["t_host"])
        if self._messages is None:  # the scan's first shot
            self._derivation.check(float(attrs["fs"]))
            self._messages = RosMessages(attrs.get("waveform_scale", 1.0),
                                         self._derivation)  # fmt: skip
            columns = {k: column_dtype(v) for k, v in record.items()}
            self._publish(self._messages.scan(attrs, columns, ()), stamp)
        volts = codes[None, :] * self._messages.waveform_scale
        derived = self._derivation.apply(pd.DataFrame([record]), volts)
        self._publish(self._messages.shot(
            record, codes, stamp,
            distances=None if derived.distances is None
            else derived.distances.iloc[0].to_dict(),
            points=derived.points,
            material=None if derived.material is None else derived.material[0],
        ), stamp)  # fmt: skip
        self.n_shots += 1

    def has_clients(self) -> bool:
        """Whether a client subscribes to a topic (e.g. to wait for Foxglove)."""
        return any(channel.has_sinks() for channel in self.channels.values())

    def _publish(self, pairs, stamp):
        for topic, message in pairs:
            self.channels[topic].log(self._messages.serialize(message), log_time=stamp)

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self._server is not None:
            self._server.stop()
            self._server = None

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()
