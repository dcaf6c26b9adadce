"""ROS 2 bags of scans (written with rosbags, read back with mcap + mcap_ros2), the
rosbag source, the trigger clock and the live view (a real WebSocket client)."""

import json
import math
import struct
import sys
import time
import tomllib
from importlib.metadata import EntryPoint
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from scipy.spatial.transform import Rotation

from pdm2learn.datasets import load_scan, make_ranging
from pdm2learn.hardware import ScanPlan
from pdm2learn.interop import (
    FRAMES,
    TOPICS,
    LiveView,
    TriggerClock,
    export_rosbag,
    load_rosbag,
)
from pdm2learn.sources import RosbagReplay, VirtualRig
from pdm2learn.workflow import fit_ranging, reconstruct

PLAN = ScanPlan.object(np.radians(np.arange(0.0, 360.0, 45.0)))  # 8 angles
RADIUS = 35.0  # mm, the steel bottle's


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """A ranging fit, a bottle scan (2 shots per point) and the scene's true
    calibration as a rig.json."""
    folder = tmp_path_factory.mktemp("interop")
    with VirtualRig("ranging_target", shots_per_point=2) as source:
        source.acquire(ScanPlan.ranging(), folder / "ranging.h5")
    ranging = fit_ranging(folder / "ranging.h5")
    with VirtualRig("steel_bottle", shots_per_point=2) as source:
        source.acquire(PLAN, folder / "bottle.h5")
    data = load_scan(folder / "bottle.h5")
    truth = data.attrs["scene"]["truth"]
    data.file.close()
    calibration = folder / "rig.json"
    calibration.write_text(json.dumps({
        "format": "pdm2learn-calibration",
        **{key: truth[key] for key in ("v", "n", "center")}, "params": {},
    }))  # fmt: skip
    return {"folder": folder, "ranging": ranging, "scan": folder / "bottle.h5",
            "calibration": calibration, "truth": truth}  # fmt: skip


@pytest.fixture(scope="module")
def bag(rig):
    path = rig["folder"] / "bottle_bag"
    summary = export_rosbag(rig["scan"], path, ranging=rig["ranging"],
                            calibration=rig["calibration"])  # fmt: skip
    return path, summary


def _mcap_messages(bag_path):
    """Every message of the bag in file order, decoded by mcap_ros2."""
    (mcap,) = bag_path.glob("*.mcap")
    with mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        return [(channel.topic, message.log_time, decoded)
                for _, channel, message, decoded
                in reader.iter_decoded_messages(log_time_order=False)]  # fmt: skip


def _stamp(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def test_bag_holds_every_shot_on_its_topics(rig, bag):
    path, summary = bag
    data = load_scan(rig["scan"])
    shots, n = data.shots, len(data.shots)
    messages = _mcap_messages(path)
    counts = {}
    for topic, _, _ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    per_shot = ["/pdm2/shot", "/pdm2/waveform", "/joint_states", "/tf",
                "/pdm2/range/oa", "/pdm2/range/us", "/pdm2/points"]  # fmt: skip
    # The steel bottle answers both modalities at every angle: one point each.
    assert counts == {"/pdm2/scan": 1, **dict.fromkeys(per_shot, n)} == summary.counts
    assert (path / "metadata.yaml").read_text().count("storage_identifier: mcap") == 1

    # Log times: in file order, never backwards; one per shot, the shot's stamp.
    log_times = np.array([t for _, t, _ in messages])
    assert (np.diff(log_times) >= 0).all()
    by_topic = {topic: [(t, m) for tp, t, m in messages if tp == topic]
                for topic in counts}  # fmt: skip
    stamps = np.array([t for t, _ in by_topic["/pdm2/shot"]])
    for topic in per_shot:
        assert [t for t, _ in by_topic[topic]] == stamps.tolist()
    for topic in ("/joint_states", "/pdm2/range/oa", "/pdm2/range/us",
                  "/pdm2/points"):  # fmt: skip
        assert [_stamp(m.header) for _, m in by_topic[topic]] == stamps.tolist()
    for _, message in by_topic["/tf"]:
        assert len({_stamp(t.header) for t in message.transforms}) == 1
    tf_stamps = [_stamp(m.transforms[0].header) for _, m in by_topic["/tf"]]
    assert tf_stamps == stamps.tolist()
    # The trigger times on the host clock: spaced exactly as the controller
    # triggered, never after the waveform arrived, and equal to it for the
    # shot delivered fastest.
    trigger_ns = shots.t_trigger.to_numpy() * 1e9
    np.testing.assert_allclose(np.diff(stamps), np.diff(trigger_ns), atol=2)
    host_ns = shots.t_host.to_numpy() * 1e9
    late = host_ns - stamps
    assert late.min() == pytest.approx(0.0, abs=1e3) and (late > -1e3).all()

    # /pdm2/scan and /pdm2/shot: the metadata and the rows, as JSON.
    scan_info = json.loads(by_topic["/pdm2/scan"][0][1].data)
    assert scan_info["attrs"]["fs"] == data.fs
    assert scan_info["attrs"]["plan"] == data.attrs["plan"]
    rows = [json.loads(m.data) for _, m in by_topic["/pdm2/shot"]]
    assert rows == _rows(shots)

    # The waveforms, in volts, with a one-dimensional layout.
    for (_, message), raw in zip(by_topic["/pdm2/waveform"], data.waveforms.raw,
                                 strict=True):  # fmt: skip
        (dim,) = message.layout.dim
        assert (dim.label, dim.size, dim.stride) == ("sample", raw.size, raw.size)
        np.testing.assert_array_equal(np.asarray(message.data) / data.waveform_scale,
                                      raw)  # fmt: skip

    # The stage axes in m and the table in rad, as joints.
    for (_, message), row in zip(by_topic["/joint_states"], rows, strict=True):
        assert message.name == ["stage_x", "stage_y", "stage_z", "turntable"]
        assert message.header.frame_id == FRAMES["stage"]
        np.testing.assert_allclose(
            message.position,
            [row["sx"] / 1e3, row["sy"] / 1e3, row["sz"] / 1e3, row["theta"]],
            rtol=1e-15)  # fmt: skip

    # Ranges in m: the ranging's readings (float32), near the planned 10 mm.
    distances = rig["ranging"].transform(np.asarray(data.waveforms))
    near, far = (d / 1e3 for d in rig["ranging"]["tof"].working_range_)
    for column, modality in enumerate(("oa", "us")):
        readings = [m for _, m in by_topic[f"/pdm2/range/{modality}"]]
        ranges = np.array([m.range for m in readings])
        np.testing.assert_allclose(ranges, distances[:, column] / 1e3, rtol=1e-6)
        np.testing.assert_allclose(ranges, shots.distance / 1e3, atol=2e-4)
        for m in readings:
            assert m.header.frame_id == FRAMES["sensor"] and m.radiation_type == 0
            assert (m.min_range, m.max_range) == pytest.approx((near, far))
            assert 0 < m.variance < 1e-9
            assert m.field_of_view == pytest.approx(2 * math.asin(0.45), rel=1e-7)

    # The points: object frame, float32 x, y, z in m and a modality byte; on
    # the bottle's surface (the true calibration), and where the frames put
    # the hit point S + d v of the stage frame.
    truth = rig["truth"]
    v = np.asarray(truth["v"])
    expected = reconstruct(rig["scan"], rig["ranging"], _calibrator(rig)).points
    clouds = [m for _, m in by_topic["/pdm2/points"]]
    transforms = [m for _, m in by_topic["/tf"]]
    for i, (cloud, tf) in enumerate(zip(clouds, transforms, strict=True)):
        assert cloud.header.frame_id == FRAMES["object"]
        assert [(f.name, f.offset, f.datatype, f.count) for f in cloud.fields] == [
            ("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1), ("modality", 12, 2, 1)]
        assert (cloud.height, cloud.width, cloud.point_step) == (1, 2, 16)
        assert cloud.row_step == 32 and not cloud.is_bigendian and cloud.is_dense
        raw = np.frombuffer(bytes(cloud.data), dtype=np.uint8).reshape(2, 16)
        xyz = raw[:, :12].copy().view("<f4").astype(float) * 1e3  # mm
        assert raw[:, 12].tolist() == [0, 1]  # OA, US
        mine = expected[expected.shot == i].sort_values("modality")
        np.testing.assert_allclose(xyz, mine[["x", "y", "z"]], atol=1e-4)
        # On the bottle, up to the ranging's bias along the tilted beam (the
        # sweep was fitted on the commanded distances: ≈ 0.1 mm short here).
        np.testing.assert_allclose(np.hypot(xyz[:, 0], xyz[:, 1]), RADIUS, atol=0.2)

        sensor, table = tf.transforms
        assert (sensor.header.frame_id, sensor.child_frame_id) == (
            FRAMES["stage"], FRAMES["sensor"])
        assert table.child_frame_id == FRAMES["object"]
        stage = np.array([rows[i][k] for k in ("sx", "sy", "sz")])
        t = sensor.transform
        np.testing.assert_allclose(
            [t.translation.x, t.translation.y, t.translation.z], stage / 1e3)
        beam = _rotation(t.rotation).apply([1.0, 0.0, 0.0])
        np.testing.assert_allclose(beam, v / np.linalg.norm(v), atol=1e-12)
        hit = (stage + distances[i, 0] * v) / 1e3  # the OA point, stage frame, m
        t = table.transform
        origin = np.array([t.translation.x, t.translation.y, t.translation.z])
        world = _rotation(t.rotation).apply(xyz[0] / 1e3) + origin
        np.testing.assert_allclose(world, hit, atol=1e-7)
    data.file.close()


def _rows(shots):
    """The shot table's rows as JSON holds them (NaN as null)."""
    return [{k: None if isinstance(v, float) and math.isnan(v) else v
             for k, v in row.items()} for row in shots.to_dict("records")]


def _calibrator(rig):
    from pdm2learn.calibration import load_calibration

    return load_calibration(rig["calibration"])


def _rotation(q):
    return Rotation.from_quat([q.x, q.y, q.z, q.w])


def test_load_rosbag_returns_the_scan(rig, bag):
    data, back = load_scan(rig["scan"]), load_rosbag(bag[0])
    assert back.shots.equals(data.shots)
    assert back.shots.dtypes.equals(data.shots.dtypes)
    np.testing.assert_array_equal(back.waveforms.raw, data.waveforms.raw[()])
    np.testing.assert_array_equal(np.asarray(back.waveforms),
                                  np.asarray(data.waveforms))  # fmt: skip
    assert back.fs == data.fs and back.attrs["scene"] == data.attrs["scene"]
    np.testing.assert_array_equal(back.time, data.time)
    np.testing.assert_array_equal(back.theta, data.theta)
    data.file.close()


def test_the_rosbag_source_records_the_bag_again(rig, bag, tmp_path):
    with RosbagReplay(bag[0], fs=10e6, n_samples=3200) as source:
        assert source.plan == PLAN and source.settings["fs"] == 10e6
        summary = source.acquire(source.plan, tmp_path / "again.h5")
        other = ScanPlan.object(np.radians([0.0, 90.0]))
        with pytest.raises(ValueError, match=r"recorded ScanPlan\('object'.*"
                           r"replay its own plan"):  # fmt: skip
            source.acquire(other, tmp_path / "other.h5")
    assert summary.complete and summary.n_recorded == 2 * len(PLAN)
    a, b = load_scan(rig["scan"]), load_scan(tmp_path / "again.h5")
    assert a.shots.equals(b.shots)
    np.testing.assert_array_equal(a.waveforms.raw[()], b.waveforms.raw[()])
    assert b.attrs["source"] == "rosbag" and b.attrs["replayed"] == str(bag[0])
    assert b.fs == a.fs and b.waveform_scale == a.waveform_scale
    assert b.attrs["scene"] == a.attrs["scene"]
    a.file.close()
    b.file.close()


def test_the_rosbag_source_is_declared_as_a_builtin_source():
    pyproject = Path(__file__).parents[1] / "pyproject.toml"
    declared = tomllib.loads(pyproject.read_text())["project"]["entry-points"]
    value = declared["pdm2learn.sources"]["rosbag"]
    assert EntryPoint("rosbag", value, "pdm2learn.sources").load() is RosbagReplay
    assert RosbagReplay.capabilities == {"replay", "resume"}


def test_pdm2_export_and_pdm2_scan_from_the_bag(rig, tmp_path, monkeypatch, capsys):
    from pdm2learn.cli import main
    from pdm2learn.plugins import _registry
    from pdm2learn.workflow import save_model

    # The entry point as pyproject.toml declares it (the installed metadata
    # has it once the package is reinstalled).
    discover = _registry._discover

    def with_rosbag(group):
        found = dict(discover(group))
        if group == "pdm2learn.sources":
            found["rosbag"] = EntryPoint("rosbag", "pdm2learn.sources:RosbagReplay",
                                         group)  # fmt: skip
        return found

    monkeypatch.setattr(_registry, "_discover", with_rosbag)
    model = save_model(rig["ranging"], tmp_path / "ranging.joblib", "ranging")
    out = tmp_path / "cli_bag"
    assert main(["export", str(rig["scan"]), "-o", str(out),
                 "--ranging", str(model)]) == 0  # fmt: skip
    assert f"16 shots -> {out}" in capsys.readouterr().out
    counts = {}
    for topic, _, _ in _mcap_messages(out):
        counts[topic] = counts.get(topic, 0) + 1
    assert counts["/pdm2/range/oa"] == 16 and "/pdm2/points" not in counts
    assert main(["export", str(rig["scan"]), "-o", str(out)]) == 1
    assert "exists; choose a new folder" in capsys.readouterr().err

    again = tmp_path / "again.h5"
    assert main(["scan", "--source", "rosbag", "--source-option", f"path={out}",
                 "--replay", str(out), "-o", str(again)]) == 0  # fmt: skip
    a, b = load_scan(rig["scan"]), load_scan(again)
    assert a.shots.equals(b.shots)
    a.file.close()
    b.file.close()


def test_export_errors_say_what_to_do(rig, tmp_path):
    with pytest.raises(ValueError, match=r"missing: t_trigger, t_host, sx, sy, sz, "
                       r"theta.*pass a scan file or load_scan"):  # fmt: skip
        export_rosbag(make_ranging(distances=[8.0, 12.0], random_state=0),
                      tmp_path / "a")  # fmt: skip
    slow = fit_ranging(make_ranging(fs=5e6, random_state=0))
    with pytest.raises(ValueError, match=r"built for waveforms sampled at 5e\+06 Hz"):
        export_rosbag(rig["scan"], tmp_path / "b", ranging=slow)
    assert not (tmp_path / "b").exists()
    with pytest.raises(ValueError, match="no /pdm2/scan, /pdm2/shot, /pdm2/waveform "
                       "topic: it was not written by pdm2 export"):  # fmt: skip
        load_rosbag(_foreign_bag(tmp_path / "chatter"))
    with pytest.raises(FileNotFoundError, match=r"no bag at .*nowhere; give"):
        load_rosbag(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="empty is not a readable ROS 2 bag"):
        load_rosbag(tmp_path / "empty")


class _FailingRanging:
    """A ranging pipeline that fails on the waveforms, as a broken model would."""

    def get_params(self, deep=True):
        return {}

    def get_feature_names_out(self):
        return np.array(["d_oa", "d_us", "d"])

    def transform(self, waveforms):
        raise RuntimeError("the model broke half way")


def test_a_failed_export_leaves_no_bag(rig, tmp_path):
    with pytest.raises(RuntimeError, match="broke half way"):
        export_rosbag(rig["scan"], tmp_path / "bag", ranging=_FailingRanging())
    assert not (tmp_path / "bag").exists()


def _foreign_bag(path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        chatter = writer.add_connection("/chatter", "std_msgs/msg/String",
                                        typestore=store)  # fmt: skip
        message = store.types["std_msgs/msg/String"](data="hello")
        writer.write(chatter, 1, store.serialize_cdr(message, message.__msgtype__))
    return path


def test_material_predictions_go_on_their_topic(tmp_path):
    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.pipeline import make_pipeline

    from pdm2learn.preprocessing import TimeWindow

    labels = ["steel", "glass"]
    plan = ScanPlan.materials(labels, records=3, angles=[0.0, np.pi])
    with VirtualRig("materials", n_samples=2000) as source:
        source.acquire(plan, tmp_path / "m.h5")
    data = load_scan(tmp_path / "m.h5")
    waveforms = np.asarray(data.waveforms)
    model = make_pipeline(TimeWindow(data.fs, 50e-6, 180e-6),
                          KNeighborsClassifier(1)).fit(waveforms, data.shots.label)
    export_rosbag(tmp_path / "m.h5", tmp_path / "bag", classifier=model)
    predicted = [m.data for topic, _, m in _mcap_messages(tmp_path / "bag")
                 if topic == "/pdm2/material"]  # fmt: skip
    assert predicted == list(model.predict(waveforms)) == list(data.shots.label)
    data.file.close()


def test_trigger_clock_offsets_each_boot_by_its_fastest_delivery():
    # Two boots of the controller; the host receives each frame 5-40 ms late.
    t_trigger = np.array([0.5, 0.6, 0.7, 0.1, 0.2])
    latency = np.array([0.020, 0.005, 0.040, 0.030, 0.010])
    boot_time = np.array([1000.0] * 3 + [2000.0] * 2)
    t_host = boot_time + t_trigger + latency
    stamps = TriggerClock.stamps(t_trigger, t_host)
    truth = (boot_time + t_trigger) * 1e9
    np.testing.assert_allclose(stamps - truth, [5e6] * 3 + [10e6] * 2, atol=1e3)
    # Live, a boot's offset improves as faster deliveries arrive.
    clock = TriggerClock()
    live = [clock.stamp(a, b) for a, b in zip(t_trigger, t_host, strict=True)]
    np.testing.assert_allclose(np.array(live) - truth,
                               [20e6, 5e6, 5e6, 30e6, 10e6], atol=1e3)  # fmt: skip
    assert (np.diff(live) > 0).all()


# -- the live view -----------------------------------------------------------------


def test_live_view_streams_a_virtual_scan_to_a_websocket_client(rig, tmp_path):
    from websockets.sync.client import connect

    plan = ScanPlan.object(np.radians([0.0, 120.0, 240.0]))
    decoders = {}
    with LiveView(port=0, ranging=rig["ranging"],
                  calibration=rig["calibration"]) as live:  # fmt: skip
        with connect(live.url, subprotocols=["foxglove.sdk.v1"], max_size=None,
                     open_timeout=10) as ws:  # fmt: skip
            assert ws.subprotocol == "foxglove.sdk.v1"
            info = json.loads(ws.recv(timeout=10))
            assert info["op"] == "serverInfo" and info["name"] == "pdm2learn"
            advertised = {}
            while len(advertised) < len(TOPICS) - 1:  # all but /pdm2/material
                message = json.loads(ws.recv(timeout=10))
                assert message["op"] == "advertise"
                advertised.update({c["id"]: c for c in message["channels"]})
            channels = list(advertised.values())
            assert {c["topic"] for c in channels} == set(TOPICS) - {"/pdm2/material"}
            for c in channels:
                assert (c["encoding"], c["schemaEncoding"]) == ("cdr", "ros2msg")
                assert c["schemaName"] == TOPICS[c["topic"]][0]
                schema = Schema(id=c["id"], name=c["schemaName"], encoding="ros2msg",
                                data=c["schema"].encode())  # fmt: skip
                decoders[c["id"]] = DecoderFactory().decoder_for("cdr", schema)
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": c["id"], "channelId": c["id"]} for c in channels]}))
            for _ in range(200):  # the server takes the subscriptions in
                if all(channel.has_sinks() for channel in live.channels.values()):
                    break
                time.sleep(0.05)
            with VirtualRig("steel_bottle") as source:
                source.acquire(plan, tmp_path / "live.h5", on_shot=live)
            expected = 1 + 7 * len(plan)  # /pdm2/scan, then 7 topics per shot
            received = []
            while len(received) < expected:
                frame = ws.recv(timeout=10)
                assert isinstance(frame, bytes) and frame[0] == 1  # message data
                subscription, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = advertised[subscription]["topic"]
                received.append((topic, log_time,
                                 decoders[subscription](frame[13:])))  # fmt: skip
    assert live.n_shots == len(plan)
    data = load_scan(tmp_path / "live.h5")
    shots = data.shots
    by_topic = {}
    for topic, log_time, message in received:
        by_topic.setdefault(topic, []).append((log_time, message))
    assert {t: len(m) for t, m in by_topic.items()} == {
        "/pdm2/scan": 1, **dict.fromkeys(set(TOPICS) - {"/pdm2/scan",
                                                        "/pdm2/material"}, 3)}
    assert json.loads(by_topic["/pdm2/scan"][0][1].data)["attrs"]["fs"] == data.fs
    rows = [json.loads(m.data) for _, m in by_topic["/pdm2/shot"]]
    assert rows == _rows(shots)
    stamps = [t for t, _ in by_topic["/pdm2/shot"]]
    assert all(np.diff(stamps) > 0)
    assert all(s <= h * 1e9 + 1e3 for s, h in zip(stamps, shots.t_host, strict=True))
    for _, message in by_topic["/pdm2/waveform"]:
        assert len(message.data) == data.waveforms.shape[1]
    np.testing.assert_array_equal(
        [np.asarray(m.data) for _, m in by_topic["/pdm2/waveform"]],
        np.asarray(data.waveforms, dtype=np.float32))
    distances = rig["ranging"].transform(np.asarray(data.waveforms))
    for column, modality in enumerate(("oa", "us")):
        ranges = [m.range for _, m in by_topic[f"/pdm2/range/{modality}"]]
        np.testing.assert_allclose(ranges, distances[:, column] / 1e3, rtol=1e-6)
        assert [_stamp(m.header) for _, m in by_topic[f"/pdm2/range/{modality}"]
                ] == stamps
    for (_, joints), theta in zip(by_topic["/joint_states"], shots.theta, strict=True):
        assert joints.position[3] == theta
    for _, cloud in by_topic["/pdm2/points"]:
        xyz = np.frombuffer(bytes(cloud.data), np.uint8).reshape(-1, 16)[:, :12]
        xyz = xyz.copy().view("<f4").astype(float) * 1e3
        np.testing.assert_allclose(np.hypot(xyz[:, 0], xyz[:, 1]), RADIUS, atol=0.2)
    data.file.close()


def test_live_view_must_be_started():
    with pytest.raises(RuntimeError, match=r"not started: call start\(\) or use"):
        LiveView().publish({}, {})


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_pdm2_live_follows_a_scan_file_while_it_is_recorded(tmp_path):
    import threading

    from websockets.sync.client import connect

    from pdm2learn.cli import main

    path, port = tmp_path / "followed.h5", _free_port()
    status = []
    server = threading.Thread(target=lambda: status.append(
        main(["live", str(path), "--port", str(port), "--interval", "0.05"])))
    server.start()
    try:
        for _ in range(200):  # until the server listens
            try:
                ws = connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                             max_size=None)  # fmt: skip
                break
            except OSError:
                time.sleep(0.05)
        with ws:
            channels = {}
            while len(channels) < 5:  # no models: no ranges, points, materials
                message = json.loads(ws.recv(timeout=10))
                channels.update({c["id"]: c for c in message.get("channels", [])})
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": i} for i in channels]}))
            # The scan starts after the viewer: the file does not exist yet.
            plan = ScanPlan.object(np.radians([0.0, 90.0, 180.0, 270.0]))
            with VirtualRig("steel_bottle", n_samples=800) as source:
                source.acquire(plan, path)
            topics = []
            while len(topics) < 1 + 4 * len(plan):  # /pdm2/scan, 4 per shot
                frame = ws.recv(timeout=10)
                topics.append(channels[struct.unpack_from("<I", frame, 1)[0]]["topic"])
                if topics[-1] == "/pdm2/shot":
                    decoder = DecoderFactory().decoder_for("cdr", Schema(
                        id=1, name="std_msgs/msg/String", encoding="ros2msg",
                        data=channels[struct.unpack_from("<I", frame, 1)[0]
                                      ]["schema"].encode()))  # fmt: skip
                    row = json.loads(decoder(frame[13:]).data)
                    assert row["shot"] == topics.count("/pdm2/shot") - 1
                    assert row["kind"] == "object" and len(row) == 22
    finally:
        server.join(timeout=30)  # the scan is done and its last client left
    assert status == [0] and not server.is_alive()
    assert sorted(set(topics)) == sorted(set(TOPICS) - {
        "/pdm2/range/oa", "/pdm2/range/us", "/pdm2/points", "/pdm2/material"})
    assert topics.count("/pdm2/waveform") == 4 and topics[0] == "/pdm2/scan"


def test_the_commands_say_which_extra_is_missing(rig, tmp_path, monkeypatch, capsys):
    from pdm2learn.cli import main

    monkeypatch.setitem(sys.modules, "rosbags", None)  # as if not installed
    assert main(["export", str(rig["scan"]), "-o", str(tmp_path / "bag")]) == 1
    assert "pdm2 export: error: ROS 2 bags and messages need the rosbags package: " \
        "pip install 'pdm2learn[ros]'." in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "foxglove", None)
    assert main(["live", str(rig["scan"]), "--no-wait"]) == 1
    assert "pdm2 live: error: The live view needs the Foxglove SDK: pip install " \
        "'pdm2learn[live]'." in capsys.readouterr().err


def test_the_scanner_calls_on_shot_after_each_shot_is_flushed(tmp_path):
    import h5py

    path, seen = tmp_path / "s.h5", []

    def listener(shot, attrs):
        with h5py.File(path, "r", swmr=True) as f:  # the shot is in the file
            seen.append((shot.shot, len(f["shot"]), attrs["fs"], attrs["source"]))

    plan = ScanPlan.object(np.radians([0.0, 180.0]))
    with VirtualRig("steel_bottle", n_samples=400, shots_per_point=2) as source:
        source.acquire(plan, path, on_shot=listener)
    assert seen == [(i, i + 1, 10e6, "virtual") for i in range(4)]


def test_follow_scan_refuses_what_is_not_a_scan_file(tmp_path):
    import h5py

    from pdm2learn.interop import follow_scan

    (tmp_path / "notes.txt").write_text("not HDF5")
    with pytest.raises(ValueError, match=r"notes\.txt is not a readable scan file"):
        next(follow_scan(tmp_path / "notes.txt"))
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f["x"] = [1, 2]
    with pytest.raises(ValueError, match=r"other\.h5 is not a pdm2learn scan file"):
        next(follow_scan(tmp_path / "other.h5"))
