"""Sensor-link frames: encoding, resynchronisation, sequence gaps, fuzzing."""

import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pdm2learn.hardware import FrameParser, encode_frame
from pdm2learn.hardware._frames import KIND_REPLY, KIND_WAVEFORM, OVERHEAD


def _stream(n_frames, n_samples=100, seed=0):
    rng = np.random.default_rng(seed)
    waves = [
        rng.integers(-32768, 32767, n_samples).astype("<i2") for _ in range(n_frames)
    ]
    frames = [
        encode_frame(KIND_WAVEFORM, i, w, tag=7, t_trigger=1000 * i, fs_hz=10_000_000,
                     n_average=4)
        for i, w in enumerate(waves)
    ]  # fmt: skip
    return waves, frames


def test_round_trip_fields_and_layout():
    wave = np.arange(-5, 5, dtype="<i2")
    data = encode_frame(KIND_WAVEFORM, 41, wave, tag=3, t_trigger=123456,
                        fs_hz=3_600_000, n_average=8, flags=1)  # fmt: skip
    assert len(data) == OVERHEAD + 2 * wave.size == 60
    assert data[:4] == b"PDM2" and data[4] == 1 and data[5] == 1
    assert int.from_bytes(data[-4:], "little") == zlib.crc32(data[:-4])
    assert int.from_bytes(data[32:36], "little") == zlib.crc32(data[:32])
    (frame,) = FrameParser().feed(data)
    assert (frame.seq, frame.tag, frame.t_trigger, frame.fs_hz) == (
        41,
        3,
        123456,
        3_600_000,
    )
    assert (frame.n_average, frame.flags, frame.count) == (8, 1, 10)
    np.testing.assert_array_equal(frame.samples, wave)
    (reply,) = FrameParser().feed(encode_frame(KIND_REPLY, 0, "ok rate=10000000"))
    assert reply.text == "ok rate=10000000"


def test_byte_by_byte_feed_gives_every_frame():
    _, frames = _stream(5)
    parser = FrameParser()
    got = [f for b in b"".join(frames) for f in parser.feed(bytes([b]))]
    assert [f.seq for f in got] == list(range(5))
    assert parser.crc_errors == parser.bytes_skipped == parser.lost == 0


def test_resync_after_corruption_and_gaps_reported():
    waves, frames = _stream(60, n_samples=500)
    rng = np.random.default_rng(1)
    bad = set(rng.choice(60, 8, replace=False).tolist())
    stream = bytearray()
    for i, f in enumerate(frames):
        f = bytearray(f)
        if i in bad:
            f[int(rng.integers(len(f)))] ^= 0x5A
        stream += b"\xffPDM\x00PD" + f  # junk with partial magic between frames
    parser = FrameParser()
    got = []
    for k in range(0, len(stream), 777):
        got += parser.feed(bytes(stream[k : k + 777]))
    assert [f.seq for f in got] == [i for i in range(60) if i not in bad]
    for f in got:
        np.testing.assert_array_equal(f.samples, waves[f.seq])
    trailing = 59 in bad  # a lost last frame has no successor to reveal the gap
    assert parser.lost == len(bad) - trailing
    assert sorted(parser.missing) == sorted(bad - {59})
    assert parser.crc_errors >= len(bad)


def test_sequence_restart_is_not_a_loss():
    parser = FrameParser()
    parser.feed(encode_frame(KIND_REPLY, 10, "a") + encode_frame(KIND_REPLY, 0, "b"))
    assert (parser.lost, parser.restarts) == (0, 1)
    parser.feed(encode_frame(KIND_REPLY, 4, "c"))
    assert parser.missing == [1, 2, 3]


def test_bogus_length_does_not_stall_the_reader():
    _, frames = _stream(3)
    head = bytearray(frames[0])
    head[24:28] = (60000).to_bytes(4, "little")  # corrupt length, header CRC now bad
    parser = FrameParser()
    got = parser.feed(bytes(head) + frames[1] + frames[2])
    assert [f.seq for f in got] == [1, 2]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"kind": 9, "seq": 0}, "kind must be 1, 2 or 3, got 9"),
        ({"kind": KIND_WAVEFORM, "seq": 0, "payload": np.zeros(65537)},
         "a waveform frame holds at most 65536 samples, got 65537"),
        ({"kind": KIND_REPLY, "seq": 0, "payload": "x" * 1025},
         "a text frame holds at most 1024 bytes, got 1025"),
    ],
)  # fmt: skip
def test_encode_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        encode_frame(**kwargs)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=4000), st.integers(1, 500))
def test_fuzz_random_bytes_never_raise(data, step):
    parser = FrameParser()
    for k in range(0, len(data), step):
        parser.feed(data[k : k + step])
    assert parser.buffered <= max(len(data), 3)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 3999), st.integers(0, 255)), max_size=20),
    st.binary(max_size=50),
    st.integers(1, 300),
)
def test_fuzz_mutated_stream_returns_only_intact_frames(flips, junk, step):
    waves, frames = _stream(8, n_samples=200)
    stream = bytearray(junk + b"".join(frames))
    for pos, value in flips:
        if pos < len(stream):
            stream[pos] = value
    parser = FrameParser()
    got = []
    for k in range(0, len(stream), step):
        got += parser.feed(bytes(stream[k : k + step]))
    seqs = [f.seq for f in got]
    assert seqs == sorted(set(seqs))
    for f in got:  # never a corrupted waveform
        np.testing.assert_array_equal(f.samples, waves[f.seq])
    intact = {i for i, f in enumerate(frames) if stream.find(f) >= 0}
    assert intact <= set(seqs)  # and every frame that survived is found


def test_sensor_link_reports_waveforms_lost_with_their_reply():
    from pdm2learn.hardware import Faults, RigEmulator, SensorLink

    with RigEmulator("stock", faults=Faults(frame_drop=0.3), seed=0) as rig:
        link = SensorLink(rig.sensor_port, timeout=0.3, trigger_timeout=0.3,
                          retries=10)  # fmt: skip
        link.open()
        link.set_record_length(100)
        waves = [link.acquire() for _ in range(20)]
        link.close()
    sent = {e["seq"]: e for e in rig.events("sensor_frame")}
    dropped = {s for s, e in sent.items() if e["fault"] and e["kind"] == 1}
    both = {s for s in dropped if sent[s + 1]["fault"]}  # reply lost as well
    assert both, "the seed must drop a waveform together with its reply"
    assert dropped <= {s for w in waves for s in w.lost}
    for w in waves:
        assert zlib.crc32(w.samples.tobytes()) == sent[w.seq]["crc"]


def test_protocol_doc_examples_are_the_encoder_output():
    from pathlib import Path

    doc = (Path(__file__).parents[1] / "docs" / "protocol.md").read_text()
    blocks = doc.split("## 5. Example", 1)[1].split("```")[1::2]
    dumps = [bytes.fromhex(b) for b in blocks if b.strip()[:2] == "50"]
    assert dumps == [
        encode_frame(KIND_REPLY, 17, "ok rate=10000000", tag=5),
        encode_frame(KIND_WAVEFORM, 18, [1, -2, 256], tag=6, t_trigger=1234567,
                     fs_hz=10_000_000, n_average=4),
    ]  # fmt: skip
    assert zlib.crc32(b"123456789") == 0xCBF43926


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 3999), st.integers(1, 300)), max_size=6),
    st.integers(1, 300),
)
def test_fuzz_bytes_dropped_from_the_stream(cuts, step):
    waves, frames = _stream(8, n_samples=200)
    stream = bytearray(b"".join(frames))
    for pos, length in cuts:
        del stream[pos : pos + length]
    parser = FrameParser()
    got = []
    for k in range(0, len(stream), step):
        got += parser.feed(bytes(stream[k : k + step]))
    got += parser.feed(b"\0" * (2 * OVERHEAD + 400))  # flush a frame waited for
    for f in got:
        np.testing.assert_array_equal(f.samples, waves[f.seq])
    intact = {i for i, f in enumerate(frames) if stream.find(f) >= 0}
    assert intact <= {f.seq for f in got}
