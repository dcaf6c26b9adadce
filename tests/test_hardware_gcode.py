"""G-code client against the Marlin emulator on pseudo-terminals (real pyserial)."""

import math
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pdm2learn.hardware import (
    BoardReset,
    Faults,
    GcodeMotion,
    MotionTimeout,
    RigDisconnected,
    RigEmulator,
    Turntable,
    TurntableError,
    parse_reply,
)
from pdm2learn.hardware._gcode import checksum, format_line

FAST = {"boot_timeout": 2.0, "probe_after": 0.3, "resend_ok_wait": 0.1, "timeout": 3.0}


def _motion(rig, **kw):
    return GcodeMotion(rig.motion_port, **{**FAST, **kw})


def test_checksums_match_marlin_examples():
    assert format_line(0, "M110 N0") == "N0 M110 N0*125"
    assert format_line(1, "G28") == "N1 G28*18"
    assert format_line(-1, "M110 N-1") == "N-1 M110 N-1*125"
    assert format_line(3, "G1 X1 ; comment") == f"N3 G1 X1*{checksum('N3 G1 X1')}"


def test_format_line_errors():
    with pytest.raises(ValueError, match="Marlin reads at most 95"):
        format_line(10, "G1 " + "X1.00000 " * 12)
    with pytest.raises(ValueError, match="give one G-code command without"):
        format_line(1, "; only a comment")


@pytest.mark.parametrize(
    ("line", "kind", "number"),
    [
        ("ok", "ok", None), ("ok T:21.3 /0.0 B:21.3 /0.0 @:0 B@:0", "ok", None),
        ("ok N12 P15 B3", "ok", None), ("Resend: 12", "resend", 12),
        ("Resend:12", "resend", 12), ("rs N12", "resend", 12), ("rs 12", "resend", 12),
        ("RESEND: N:7", "resend", 7), ("start", "start", None),
        ("echo:busy: processing", "busy", None), ("echo:Unknown command: \"X\"", "echo",
                                                    None),
    ],
)  # fmt: skip
def test_reply_forms(line, kind, number):
    reply = parse_reply(line)
    assert reply.kind == kind and reply.line == number


def test_position_and_errors_parse():
    r = parse_reply("X:0.00 Y:127.00 Z:145.00 E:0.00 Count X: 0 Y:10160 Z:116000")
    assert r.position == {"x": 0.0, "y": 127.0, "z": 145.0, "e": 0.0}
    r = parse_reply("Error:checksum mismatch, Last Line: 41")
    assert (r.kind, r.last_line, r.fatal) == ("error", 41, False)
    assert parse_reply("Error:Printer halted. kill() called!").fatal


@settings(max_examples=500, deadline=None)
@given(st.text(max_size=200))
def test_fuzz_reply_parser(text):
    reply = parse_reply(text)
    assert reply.kind in {"ok", "resend", "error", "start", "busy", "echo", "position",
                          "other"}  # fmt: skip


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(["Resend: {}", "rs N{}", "Error:checksum mismatch, Last Line: {}",
                     "X:{}.00 Y:2.50 Z:-1.00 E:0.00 Count X:0 Y:0 Z:0"]),
    st.integers(0, 99999), st.integers(0, 60),
    st.characters(blacklist_categories=("Nd", "Zs", "Cc"),
                  blacklist_characters="-.\u0085\u2028\u2029"),
)  # fmt: skip
def test_fuzz_garbled_byte_never_gives_another_number(template, n, pos, char):
    # A byte garbled into anything but a digit, sign, point or blank (those
    # can make another valid number) never yields a wrong line or position.
    text = template.format(n)
    garbled = text[:pos] + char + text[pos + 1 :]
    reply = parse_reply(garbled)
    value = reply.line if reply.line is not None else reply.last_line
    if reply.position is not None:
        value = reply.position["x"]
    assert value is None or value == n


@pytest.mark.parametrize(
    ("flavour", "resend_ok"), [("stock", None), ("marlin2", None), ("marlin2", "never")]
)
def test_session_on_both_flavours(flavour, resend_ok):
    with RigEmulator(flavour, resend_ok=resend_ok) as rig, _motion(rig) as m:
        assert m.banner[0] == "start"
        if flavour == "stock":
            assert m.firmware == {}  # stock M115 prints only ok
        else:
            assert m.firmware["FIRMWARE_NAME"].startswith("Marlin 2.1")
            assert m.firmware["Cap:EEPROM"] == "1"
        m.home()
        m.move_to(x=120.5, y=30, z=10.25, feedrate=40)
        p = m.position()
        assert (p.x, p.y, p.z) == (120.5, 30.0, 10.25)
        executed = [e["text"] for e in rig.events("motion_exec")]
        assert executed[:4] == ["M110 N0", "M115", "M84 S0", "G90"]
        assert "G1 X120.500 Y30.000 Z10.250 F2400" in executed
        with pytest.raises(ValueError, match=r"outside the stage's soft limits"):
            m.move_to(x=500)


def _moves_once(rig, m, n=60):
    targets = [(10 + i, 20 + (i % 7), 5 + (i % 3)) for i in range(n)]
    for x, y, z in targets:
        m.move_to(x=x, y=y, z=z, feedrate=100)
    assert m.position().x == targets[-1][0]
    executed = [(e["number"], e["text"]) for e in rig.events("motion_exec")]
    moves = [e for e in executed if e[1].startswith("G1 X")]
    assert [t for _, t in moves] == [
        f"G1 X{x:.3f} Y{y:.3f} Z{z:.3f} F6000" for x, y, z in targets
    ]
    # No line executed twice (the handshake M110 may be: it is idempotent).
    numbers = [num for num, t in executed if num is not None and t[:4] != "M110"]
    assert numbers == sorted(set(numbers))
    return executed


@pytest.mark.parametrize("resend_ok", ["always", "never"])
def test_faults_every_move_exactly_once(resend_ok):
    faults = Faults(corrupt_rx=0.02, corrupt_tx=0.01, drop_tx=0.01, resend_storm=0.03)
    with RigEmulator("stock", faults=faults, resend_ok=resend_ok, seed=3) as rig:
        with _motion(rig) as m:
            _moves_once(rig, m)
            assert m.resends > 0
            assert rig.events("motion_resend_storm")
            assert rig.events("motion_rx_corrupted")


def test_stall_shorter_than_timeout_is_waited_out():
    faults = Faults(stall=0.05, stall_time=0.5)
    with RigEmulator("marlin2", faults=faults, seed=5) as rig, _motion(rig) as m:
        _moves_once(rig, m, n=30)
        assert rig.events("motion_stall")


def test_board_reset_mid_session_is_reported():
    with RigEmulator("stock", faults=Faults(reset_after=3)) as rig, _motion(rig) as m:
        m.move_to(x=1)
        m.move_to(x=2)
        with pytest.raises(BoardReset, match=r"reset while running 'G1 X3\.000'"):
            m.move_to(x=3)
        assert not m.is_open
        m.connect()  # a fresh session works
        assert m.position().x == 0.0


def test_disconnect_and_silence_end_in_clear_errors():
    with RigEmulator("stock", faults=Faults(disconnect_after=2)) as rig:
        m = _motion(rig).connect()
        m.move_to(x=1)
        with pytest.raises(RigDisconnected, match="Check the cable"):
            m.move_to(x=2)
        m.close()
    with RigEmulator("stock", faults=Faults(stall=1.0, stall_time=5.0)) as rig:
        m = GcodeMotion(rig.motion_port, boot_timeout=1.0, probe_after=0.2)
        t0 = time.monotonic()
        with pytest.raises(
            MotionTimeout, match=r"no 'ok' for|no answer to the handshake"
        ):
            m.connect()
        assert time.monotonic() - t0 < 10
        m.close()


def test_extruder_turntable_guards_and_split():
    with RigEmulator("stock", degrees_per_unit=0.5) as rig, _motion(rig) as m:
        table = Turntable.from_config(
            {"wiring": "extruder", "degrees_per_unit": 0.5, "max_units_per_move": 500},
            motion=m,
        )
        m.send("M302 P0")  # protection on: the first move would be swallowed
        with pytest.raises(TurntableError, match="cold extrusion prevented"):
            table.backend.rotate_to(0.1)
        table.setup(0.0)  # sends M302 P1
        table.rotate_to(2 * 3.141592653589793)  # 360° = 720 units: two moves
        e_moves = [e["text"] for e in rig.events("motion_exec") if " E" in e["text"]]
        assert e_moves[-2:] == ["G1 E500.0000 F3600", "G1 E720.0000 F3600"]
        assert rig.angle == pytest.approx(2 * 3.141592653589793)
        assert table.angle_from(m.position()) == pytest.approx(2 * 3.141592653589793)


class _Script:
    """Deterministic line faults on the emulated board (review regressions).

    ``corrupt`` names commands whose first arrival is garbled on the wire;
    ``tx`` maps a prefix of a firmware line to what becomes of its next
    occurrences (``None`` drops it, a string replaces it), in order.
    """

    def __init__(self, rig, corrupt=(), tx=None):
        self.corrupt = list(corrupt)
        self.tx = {k: list(v) for k, v in (tx or {}).items()}
        board = rig._motion
        process, emit = board.process, board.emit

        def garbled_process(line):
            for command in self.corrupt:
                if command in line:
                    self.corrupt.remove(command)
                    line = line.replace(command, command[:-1] + "7", 1)
                    break
            process(line)

        def faulty_emit(line):
            for prefix, fates in self.tx.items():
                if line.startswith(prefix) and fates:
                    fate = fates.pop(0)
                    if fate is None:
                        return
                    line = fate
                    break
            emit(line)

        board.process, board.emit = garbled_process, faulty_emit


def _executed(rig):
    return [e["text"] for e in rig.events("motion_exec")]


def test_garbled_line_error_still_means_resend():
    with RigEmulator("stock") as rig, _motion(rig) as m:
        garbled = "Error:\ufffdhecksum mismatch, Last Line: 4"
        _Script(rig, corrupt=["G1 X1.000"], tx={"Error:checksum": [garbled]})
        m.move_to(x=1)
        assert _executed(rig)[-1] == "G1 X1.000"


@pytest.mark.parametrize("flavour", ["stock", "marlin2"])
def test_lost_resend_before_ok_does_not_ack_the_rejected_line(flavour):
    with RigEmulator(flavour) as rig, _motion(rig) as m:
        _Script(rig, corrupt=["G1 X1.000"], tx={"Resend:": [None]})
        m.move_to(x=1)  # the ok after the lost Resend: must not acknowledge it
        assert _executed(rig)[-1] == "G1 X1.000"


def test_duplicate_answered_during_a_resend_advances():
    with RigEmulator("stock") as rig, _motion(rig) as m:
        # G1 X1 is garbled and its Error and Resend are lost, so its ok seems
        # to acknowledge it; G1 X2 then makes the firmware ask for it again, and
        # the ok of that resend is lost too.
        fates = {"Error:": [None], "Resend:": [None], "ok": ["ok", "ok", None]}
        _Script(rig, corrupt=["G1 X1.000"], tx=fates)
        m.move_to(x=1)
        m.move_to(x=2)
        assert _executed(rig)[-2:] == ["G1 X1.000", "G1 X2.000"]
        assert m.position().x == 2.0


def test_reset_with_lost_start_is_reported_not_replayed():
    with RigEmulator("stock") as rig, _motion(rig) as m:
        m.move_to(x=1)
        n_exec = len(_executed(rig))
        _Script(rig, tx={"start": [None]})
        rig.reset()
        time.sleep(0.2)  # the banner, without its start, arrives
        with pytest.raises(BoardReset, match="asked for line 1"):
            m.move_to(x=2)
        assert _executed(rig)[n_exec:] == []  # nothing of the session replayed


def test_garbled_numbers_are_not_taken_for_other_numbers():
    assert parse_reply("Resend: 4\ufffd").kind == "other"
    assert parse_reply("Error:checksum mismatch, Last Line: 4\ufffd").last_line is None
    assert parse_reply("X:5\ufffd.00 Y:1.00 Z:2.00 E:0.00 Count X:4080").kind == "other"
    assert parse_reply("X:51.00 Y:1.00 Z:2.00 E:0.00 Count X:4\ufffd80").position


@pytest.mark.parametrize("resend_ok", ["always", "never"])
def test_request_for_an_older_line_then_the_next_one_goes_on(resend_ok):
    with RigEmulator("marlin2", resend_ok=resend_ok) as rig, _motion(rig) as m:
        m.move_to(x=1)  # line 4
        # line 5 is garbled; the firmware's request for it arrives as one for
        # line 4, whose duplicate it rejects by asking for line 5.
        _Script(rig, corrupt=["G1 X2.000"], tx={"Resend:": ["Resend: 4"]})
        m.move_to(x=2)
        assert _executed(rig)[-2:] == ["G1 X1.000", "G1 X2.000"]


def test_line_error_without_resend_or_ok_is_acted_on():
    with RigEmulator("marlin2", resend_ok="never") as rig, _motion(rig) as m:
        _Script(rig, corrupt=["G1 X1.000"], tx={"Resend:": [None]})
        m.move_to(x=1)  # no Resend:, no ok: the error's Last Line says what to do
        assert _executed(rig)[-1] == "G1 X1.000" and m.resends == 1


def test_serial_and_separate_axis_turntable_wirings():
    import os
    import threading
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    received = []

    def controller():  # answers "ROT"/"ZERO" with ok, anything else with error
        buf = b""
        while True:
            try:
                buf += os.read(master, 256)
            except OSError:  # the test closed the port
                return
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                received.append(line.decode())
                ok = line.startswith((b"ROT ", b"ZERO "))
                os.write(master, b"busy\nok\n" if ok else b"error: bad\n")

    thread = threading.Thread(target=controller, daemon=True)
    thread.start()
    table = Turntable.from_config(
        {"wiring": "serial", "port": os.ttyname(slave), "zero": "ZERO {degrees:.1f}"}
    )
    table.setup(0.5)
    table.rotate(0.25)
    assert received == ["ZERO 28.6", "ROT 42.972"]
    assert table.angle == 0.75 and table.angle_from(None) == 0.75
    table.backend.move = "BAD {delta:.1f}"
    with pytest.raises(TurntableError, match=r"refused 'BAD 14\.3'"):
        table.rotate(0.25)
    table.backend.close()
    os.close(slave)
    thread.join(timeout=2)
    os.close(master)
    with RigEmulator("marlin2") as rig:  # a second G-code board, axis A
        table = Turntable.from_config(
            {"wiring": "axis", "axis": "A", "port": rig.motion_port,
             "degrees_per_unit": 1.0}
        )  # fmt: skip
        table.backend.motion.boot_timeout = 2.0
        table.setup(0.0)
        table.rotate_to(math.pi / 2)
        assert _executed(rig)[-2:] == ["G92 A0.0000", "G1 A90.0000 F1800"]
        table.backend.motion.close()
