"""The ``pdm2`` command line on user errors, interruptions and closed pipes.

Every subcommand's wrong options end in one line naming the value and the fix
with exit status 2, before any work; Ctrl-C ends with 130 and a closed pipe
with 141, never with a traceback. Also: help text and defaults for every
option, and each stage's method chosen by plugin name.
"""

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pdm2learn.cli import build_parser, main


def _status(argv):
    """``main(argv)``'s exit status, whether argparse or the command decided it."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def _subcommands():
    parser = build_parser()
    (commands,) = [a for a in parser._actions if a.dest == "command"]
    return commands.choices


# (argv, the end of the error line). Parsed in a temporary folder, so relative
# output names are fresh files there.
USAGE_ERRORS = [
    (["demo", "--fs", "1e6"],
     "pdm2 demo: error: unrecognized arguments: --fs 1e6 (pdm2 demo --help "
     "lists its options)"),
    (["demo", "--classifier", "nope"],
     "argument --classifier: 'nope' is not an installed classifiers plugin; "
     "installed: "),
    (["demo", "--records", "0"],
     "argument --records: must be an integer >= 1, got '0'"),
    (["ranging-demo", "--fs", "-1"], "argument --fs: must be > 0 Hz, got '-1'"),
    (["scan", "--emulate", "--angles", "foo", "-o", "s.h5"],
     "argument --angles: must be start:stop:step or numbers separated by "
     "commas, got 'foo'"),
    (["scan", "--emulate", "--turntable", '{"wiring": ', "-o", "s.h5"],
     """argument --turntable: must be a JSON object, got '{"wiring": '"""),
    (["scan", "--emulate", "-o", "s.csv"],
     "argument -o/--output: must end in .h5 or .hdf5 (the format is chosen by "
     "the extension), got 's.csv'"),
    (["scan", "--emulate", "-o", "missing/s.h5"],
     "argument -o/--output: the folder 'missing' does not exist; create it or "
     "write elsewhere, got 'missing/s.h5'"),
    (["scan", "--emulate", "--salvage", "-o", "s.h5"],
     "pdm2 scan: error: --salvage rewrites a damaged file to resume it: give "
     "--resume too"),
    (["scan", "--source", "tripod", "-o", "s.h5"],
     "argument --source: 'tripod' is not an installed sources plugin; "
     "installed: "),
    (["emulate", "--faults", "{bad"],
     "argument --faults: must be a JSON object, got '{bad'"),
    (["emulate", "--faults", '{"stal": 0.5}'],
     "pdm2 emulate: error: --faults has no 'stal'; the faults are corrupt_rx, "),
    (["emulate", "--time-scale", "-1"],
     "argument --time-scale: must be >= 0, got '-1'"),
    (["fit", "r.h5", "-o", "r.pkl"],
     "argument -o/--output: must end in .joblib (the format is chosen by the "
     "extension), got 'r.pkl'"),
    (["fit", "r.h5", "-o", "r.joblib", "--tof", "zero-crossing"],
     "argument --tof: 'zero-crossing' is not an installed tof plugin; "
     "installed: "),
    (["calibrate", "c.h5", "--ranging", "r.joblib", "-o", "rig.yaml"],
     "argument -o/--output: must end in .json (the format is chosen by the "
     "extension), got 'rig.yaml'"),
    (["calibrate", "c.h5", "--ranging", "r.joblib", "--calibrator", "tripod"],
     "argument --calibrator: 'tripod' is not an installed calibrators plugin; "
     "installed: "),
    (["calibrate", "c.h5", "--ranging", "r.joblib", "--calibrator", "beam", "-o",
      "rig.json"],
     "pdm2 calibrate: error: rig.json holds a turntable calibration; "
     "--calibrator beam gives only the beam direction (printed): drop -o, or "
     "use --calibrator turntable"),
    (["calibrate", "--virtual", "--calibrator", "beam"],
     "--virtual runs the paper's turntable calibration; drop --calibrator and "
     "--set"),
    (["reconstruct", "--virtual", "--output", "x.xyz"],
     "argument -o/--output: must end in .ply or .csv (the format is chosen by "
     "the extension), got 'x.xyz'"),
    (["reconstruct", "o.h5", "--reconstructor", "mesh"],
     "argument --reconstructor: 'mesh' is not an installed reconstructors "
     "plugin; installed: default"),
    (["reconstruct", "o.h5", "--figure", "c.bmp"],
     "argument --figure: must end in .png or .pdf or"),
    (["classify", "--virtual", "--trials", "0"],
     "argument --trials: must be an integer >= 1, got '0'"),
    (["classify", "--virtual", "--cv", "1"],
     "argument --cv: must be an integer >= 2, got '1'"),
    (["classify", "--virtual", "--n-jobs", "0"],
     "argument --n-jobs: must be a number of processes >= 1, or -1 for every "
     "core, got '0'"),
    (["classify", "--virtual", "--set", "window_size"],
     "argument --set: must be KEY=VALUE, got 'window_size'"),
    (["classify", "m.h5", "-o", "m.csv"],
     "pdm2 classify: error: training writes the model to a .joblib file; got -o "
     "'m.csv' (a .csv is for predictions, with --model)"),
    (["classify", "m.h5", "--model", "m.joblib", "-o", "p.joblib"],
     "pdm2 classify: error: with --model, -o is the predictions' CSV file "
     "(.csv), got 'p.joblib'"),
    (["classify", "--virtual", "-o", "m.joblib"],
     "--virtual simulates its records and writes no model or predictions"),
    (["plugins", "--all"], "pdm2 plugins: error: unrecognized arguments: --all"),
    (["simulate", "ranging", "-o", "r.csv"],
     "pdm2 simulate: error: the ranging dataset writes an HDF5 scan file (.h5 "
     "or .hdf5); got 'r.csv': name the output e.g. ranging.h5."),
    (["simulate", "object", "-o", "missing/o.h5"],
     "pdm2 simulate: error: the folder 'missing' of -o does not exist; create it "
     "or write elsewhere."),
    (["beam-profile", "--span", "0"], "argument --span: must be > 0 mm, got '0'"),
    (["export", "s.h5"], "the following arguments are required: -o/--output"),
    (["live", "s.h5", "--port", "70000"],
     "argument --port: must be a TCP port 1-65535, got '70000'"),
    (["live", "s.h5", "--interval", "0"],
     "argument --interval: must be > 0 s, got '0'"),
    (["surface-angle", "--angles", "95"],
     "argument --angles: must be an angle in degrees within ±90, got '95'"),
]  # fmt: skip


@pytest.mark.parametrize(("argv", "message"), USAGE_ERRORS,
                         ids=[" ".join(a) for a, _ in USAGE_ERRORS])  # fmt: skip
def test_a_usage_error_is_refused_before_any_work(argv, message, tmp_path,
                                                  monkeypatch, capsys):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert _status(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # nothing ran
    lines = captured.err.splitlines()
    assert lines[0].startswith(f"usage: pdm2 {argv[0]} ")
    assert message in lines[-1] and lines[-1].startswith(f"pdm2 {argv[0]}: error: ")
    assert "Traceback" not in captured.err
    assert list(tmp_path.iterdir()) == []  # no file written, not even a lock


def test_every_subcommand_has_an_error_case():
    assert {argv[0] for argv, _ in USAGE_ERRORS} >= set(_subcommands())


def test_every_option_has_help_and_shows_its_default():
    for name, parser in _subcommands().items():
        formatter = parser._get_formatter()
        for action in parser._actions:
            assert action.help, (name, action.dest)
            help_text = formatter._expand_help(action)
            given = not (action.default is None or action.default is False
                         or action.default == "==SUPPRESS==")  # fmt: skip
            if given and action.option_strings:
                assert "default" in help_text, (name, action.dest)
                assert help_text.count("default:") == 1, help_text  # not twice
            if isinstance(action.default, float) and "%(default)" not in action.help:
                assert f"(default: {action.default:g})" in help_text  # 1e+07
        assert "exit status: 0 success, 1 failed, 2 usage error, 130" in (
            parser.format_help()
        )


def test_help_documents_the_exit_statuses_like_the_readme(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    for code, meaning in [("0", "success"), ("1", "the command failed"),
                          ("2", "usage error"), ("130", "interrupted"),
                          ("141", "the reader of the output went away")]:  # fmt: skip
        assert f"  {code:4s} {meaning}" in text
        assert f"| {code} | {meaning}" in readme
    assert "--quiet hides it" in text


def test_scan_into_an_existing_file_says_resume_before_opening_the_rig(
    tmp_path, monkeypatch, capsys
):
    from pdm2learn.cli import _scan
    from pdm2learn.datasets import make_object_scan, save_scan

    out = save_scan(tmp_path / "s5.h5", make_object_scan(n_angles=5, random_state=0))

    def never(args):
        raise AssertionError("the source was opened")

    monkeypatch.setattr(_scan, "_source", never)
    assert main(["scan", "--motion", "/dev/none0", "--sensor", "/dev/none1", "-o",
                 str(out)]) == 1  # fmt: skip
    err = capsys.readouterr().err
    assert err == (f"scan not started: {out} exists (5 shots); add --resume to "
                   "continue it with the same options, or choose another -o.\n")
    assert "resume=True" not in err


def test_scan_with_a_bad_port_says_no_file_was_made(tmp_path, capsys):
    out = tmp_path / "s5.h5"
    argv = ["scan", "--motion", str(tmp_path / "ttyNONE"), "--sensor",
            str(tmp_path / "ttyNONE2"), "--plan", "ranging", "-o",
            str(out)]  # fmt: skip
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "cannot open serial port" in err and "ttyNONE" in err
    assert err.rstrip().endswith(f"no shot was recorded; {out} was not created.")
    assert "--resume" not in err and not out.exists()


def _fake_plugin(monkeypatch, stage, name, target, alone=False):
    """Register ``name`` in ``stage`` as an installed package would.

    ``alone``: the registry then holds only the built-in ``boss`` classifier
    beside it, so what else is installed in the environment does not matter.
    """
    from importlib.metadata import EntryPoint

    from pdm2learn.plugins import _registry

    real = _registry._discover
    boss = real("pdm2learn.classifiers")["boss"]

    def discover(group):
        if alone:
            found = {"boss": boss} if group == "pdm2learn.classifiers" else {}
        else:
            found = dict(real(group))
        if group == f"pdm2learn.{stage}" and name is not None:
            found[name] = EntryPoint(name=name, value=target, group=group)
        return found

    monkeypatch.setattr(_registry, "_discover", discover)


def test_plugins_check_marks_a_broken_plugin_and_fails(monkeypatch, capsys):
    _fake_plugin(monkeypatch, "classifiers", None, None, alone=True)
    assert main(["plugins", "--check"]) == 0
    assert capsys.readouterr().out.endswith("every plugin loads\n")
    _fake_plugin(monkeypatch, "classifiers", "broken", "no_such_module_x:Thing",
                 alone=True)  # fmt: skip
    assert main(["plugins"]) == 0  # listing reads metadata only
    assert "BROKEN" not in capsys.readouterr().out
    assert main(["plugins", "--check"]) == 1
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    row = lines.index(next(line for line in lines if line.startswith("  broken ")))
    assert lines[row].endswith("(an unknown distribution)  BROKEN")
    assert lines[row + 1].strip().startswith(
        "Could not load pdm2learn.classifiers plugin 'broken' (no_such_module_x:"
        "Thing) from an unknown distribution: ModuleNotFoundError"
    )
    assert lines[row - 1].startswith("  boss ") and "BROKEN" not in lines[row - 1]
    assert captured.err == (
        "pdm2 plugins: error: 1 plugin(s) do not load (classifiers:broken); "
        "reinstall or remove the packages named above\n"
    )  # one line: no raw warning
    assert "every plugin loads" not in captured.out


def test_unknown_plugin_names_list_the_installed_ones(monkeypatch, capsys):
    _fake_plugin(monkeypatch, "calibrators", "tripod", "no_such_module_x:Tripod")
    assert _status(["calibrate", "c.h5", "--ranging", "r", "--calibrator",
                    "tripd"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "'tripd' is not an installed calibrators plugin; installed: beam, " in err
    assert "tripod, turntable" in err and err.endswith("(pdm2 plugins lists them)\n")


@pytest.fixture(scope="module")
def rig_files(tmp_path_factory):
    """A ranging model, a calibration scan and an object scan, as files."""
    from pdm2learn.datasets import (
        make_calibration,
        make_object_scan,
        make_ranging,
        save_scan,
    )
    from pdm2learn.workflow import fit_ranging, save_model

    folder = tmp_path_factory.mktemp("rig")
    grid = np.arange(6.0, 18.01, 0.5)
    ranging = fit_ranging(make_ranging(distances=grid, random_state=0))
    scene = make_calibration(random_state=1)
    calibration = save_scan(folder / "cal.h5", scene)
    objects = make_object_scan("steel_bottle", n_angles=12, random_state=2)
    del objects["contour"]  # unscored: registration to the truth is slow
    return {
        "ranging": save_model(ranging, folder / "ranging.joblib", "ranging"),
        "calibration": calibration,
        "object": save_scan(folder / "obj.h5", objects),
        "truth": scene.truth,
        "folder": folder,
    }


def test_calibrate_and_reconstruct_choose_their_method(rig_files, capsys):
    files = rig_files
    argv = ["calibrate", str(files["calibration"]), "--ranging",
            str(files["ranging"])]  # fmt: skip
    assert main([*argv, "--calibrator", "beam"]) == 0
    captured = capsys.readouterr()
    assert "Beam direction (beam, estimate ± 1σ)" in captured.out
    error = float(captured.out.split("error against the scene's truth: v ")[1][:5])
    assert error < 0.5  # degrees
    assert "fitting the beam calibration ..." in captured.err  # the step, timed
    rig = files["folder"] / "rig.json"
    assert main([*argv, "--set", "refine=false", "-q", "-o", str(rig)]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # --quiet
    assert f"calibration: {rig}" in captured.out
    points = files["folder"] / "points.csv"
    assert main(["reconstruct", str(files["object"]), "--ranging",
                 str(files["ranging"]), "--calibration", str(rig), "--reconstructor",
                 "default", "--set", 'modalities=["us"]', "-o", str(points)]) == 0
    captured = capsys.readouterr()
    assert "OA 0 points, US 12 points" in captured.out
    assert set(pd.read_csv(points)["modality"]) == {"us"}
    assert "ranging [" in captured.err and "12/12 shots" in captured.err
    assert main(["reconstruct", str(files["object"]), "--ranging",
                 str(files["ranging"]), "--calibration", str(rig), "--set",
                 "mode=mesh", "-o", str(points)]) == 1  # fmt: skip
    assert ("pdm2 reconstruct: error: The reconstructors plugin 'default' "
            "(Reconstructor) has no parameter 'mode'; its parameters are "
            "calibrator, modalities.") in capsys.readouterr().err  # fmt: skip


def test_classify_shows_its_trials_and_takes_a_classifier(tmp_path, capsys):
    argv = ["classify", "--virtual", "--n-per-class", "4", "--trials", "2",
            "--classifier", "boss", "--set", "window_size=12"]  # fmt: skip
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "boss: accuracy" in captured.out
    # Into a log (not a terminal) the bar is one line per tenth; the last:
    assert "boss trials [" in captured.err and "2/2 trials" in captured.err
    assert main([*argv, "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def _pdm2(*argv, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "pdm2learn.cli", *argv],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            **kwargs)  # fmt: skip


def _wait_for(stream, marker):
    """Read ``stream`` until ``marker`` (bytes) appears; what was read."""
    seen = b""
    while marker not in seen:
        byte = stream.read(1)
        if not byte:
            raise AssertionError(f"ended before {marker!r}: {seen!r}")
        seen += byte
    return seen


def _wait_for_workers(pid, timeout=60.0):
    """Wait until ``pid`` has started a joblib (loky) worker process; its
    ``/proc`` folder."""
    import time

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for proc in Path("/proc").iterdir():
            try:
                stat = (proc / "stat").read_text()
                parent = int(stat.rsplit(")", 1)[1].split()[1])
                command = (proc / "cmdline").read_bytes()
            except (OSError, ValueError, IndexError):
                continue  # not a process, or it ended meanwhile
            if parent == pid and b"popen_loky_posix" in command:
                return proc
        time.sleep(0.005)
    raise AssertionError("no worker process started")


@pytest.mark.parametrize(
    ("argv", "marker"),
    [
        (["classify", "--virtual", "--n-per-class", "10", "--trials", "50",
          "--classifier", "boss"], b"s\n"),  # the records are simulated
        (["reconstruct", "--virtual", "--fs", "5e6"], b"..."),  # while fitting
        # While joblib's workers start: they must not print tracebacks either.
        (["classify", "--virtual", "--n-per-class", "10", "--trials", "50",
          "--classifier", "boss", "--n-jobs", "2"], "workers"),
    ],
    ids=["classify", "reconstruct", "classify-workers"],
)  # fmt: skip
def test_ctrl_c_ends_with_130_and_no_traceback(argv, marker):
    # A terminal's Ctrl-C signals the whole process group, workers included.
    child = _pdm2(*argv, start_new_session=True)
    try:
        if marker == "workers":
            before = _wait_for(child.stderr, b"s\n")  # the records are simulated
            worker = _wait_for_workers(child.pid)
            # Started with SIGINT blocked (bit 2 of the mask), so however far
            # its start-up has come, a worker never gets the Ctrl-C.
            status = (worker / "status").read_text()
            blocked = int(status.split("SigBlk:")[1].split()[0], 16)
            assert blocked & 1 << (signal.SIGINT - 1)
        else:
            before = _wait_for(child.stderr, marker)
        os.killpg(child.pid, signal.SIGINT)
        _, err = child.communicate(timeout=60)
    finally:
        child.kill()
    err = (before + err).decode()
    assert child.returncode == 130, err
    assert "Traceback" not in err
    assert err.rstrip().endswith(f"pdm2 {argv[0]}: interrupted")


def test_a_closed_pipe_ends_quietly_with_141():
    child = _pdm2("plugins")
    child.stdout.close()  # the reader is gone before the first line is written
    err = child.stderr.read().decode()
    assert child.wait(timeout=60) == 141
    assert err == ""


def test_a_closed_pipe_in_process_is_status_141(monkeypatch, capsys):
    import pdm2learn.plugins

    def closed(stage):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(pdm2learn.plugins, "describe", closed)
    assert main(["plugins"]) == 141
    assert capsys.readouterr().err == ""
