"""The ``pdm2`` command line: every subcommand, lazy imports and error reports.

The scan, emulate, classify, beam-profile and surface-angle commands are also
run beside their stages (tests/test_hardware_scanner.py, test_scan_resume.py,
test_materials.py, test_experiments_beam.py, test_experiments_tilt.py).
"""

import subprocess
import sys

import numpy as np
import pytest

import pdm2learn
from pdm2learn.cli import main

HEAVY = ("numpy", "scipy", "sklearn", "sktime", "pandas", "h5py", "matplotlib",
         "serial")  # fmt: skip


def test_ranging_demo_prints_the_summary_and_writes_figures(tmp_path, capsys):
    assert main(["ranging-demo", "--output-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert {p.name for p in tmp_path.iterdir()} >= {"ranging_oa.png", "ranging_us.png"}
    rows = [line.split() for line in out.splitlines() if line.startswith("  OA ")]
    rows += [line.split() for line in out.splitlines() if line.startswith("  US ")]
    assert [r[0] for r in rows] == ["OA", "US"]
    for row in rows:
        tof_error_us, raw, rectified, in_focus, paper = map(float, row[2:])
        assert tof_error_us < 0.3
        # Rectification must beat the raw c × ToF conversion and the paper.
        assert rectified < raw
        assert rectified < paper
        assert in_focus < 0.05
    assert np.isfinite([float(v) for v in rows[0][2:]]).all()


def test_plugins_lists_the_built_ins(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "cross-correlation" in out
    assert "pdm2learn.tof:CrossCorrelationToF" in out
    assert "polynomial" in out


def test_unknown_command_exits_with_usage(capsys):
    with pytest.raises(SystemExit) as excinfo:
        main(["frobnicate"])
    assert excinfo.value.code == 2
    assert "invalid choice: 'frobnicate'" in capsys.readouterr().err


def test_simulate_writes_files_the_loaders_read(tmp_path, capsys):
    from pdm2learn.datasets import load_scan, load_ts, make_materials, make_ranging

    assert main(["simulate", "ranging", "-o", str(tmp_path / "r.h5")]) == 0
    scan = load_scan(tmp_path / "r.h5")
    np.testing.assert_array_equal(
        scan.waveforms[:], make_ranging(random_state=0).waveforms
    )
    scan.file.close()
    path = tmp_path / "c.ts"
    assert main(["simulate", "materials", "--kind", "challenging", "--n-per-class",
                 "2", "--seed", "3", "-o", str(path)]) == 0  # fmt: skip
    X, y = load_ts(path)
    expected = make_materials("challenging", n_per_class=2, random_state=3)
    np.testing.assert_allclose(X, expected.waveforms)
    np.testing.assert_array_equal(y, expected.target)
    assert main(["simulate", "object", "--object", "apple", "-o",
                 str(tmp_path / "o.h5")]) == 0  # fmt: skip
    scan = load_scan(tmp_path / "o.h5")
    assert scan.waveforms.shape[0] == scan.theta.shape[0] == 120
    scan.file.close()
    capsys.readouterr()
    assert main(["simulate", "materials", "-o", str(tmp_path / "m.h5")]) == 2
    assert "writes a .ts file; got 'm.h5'" in capsys.readouterr().err


def _parsers_of(module):
    """The subcommand names ``module.add_parsers`` adds."""
    import argparse

    commands = argparse.ArgumentParser().add_subparsers()
    module.add_parsers(commands, [])
    return list(commands.choices)


def _run_pdm2(*argv, env=None):
    """``pdm2 ARGV`` in a fresh interpreter, as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "pdm2learn.cli", *argv],
        capture_output=True, text=True, timeout=60, env=env,
    )  # fmt: skip


def test_help_imports_no_stage_and_no_heavy_library():
    from pdm2learn.cli._main import _COMMANDS

    commands = sorted({name for module in _COMMANDS
                       for name in _parsers_of(module)})  # fmt: skip
    assert {"demo", "scan", "classify", "surface-angle"} <= set(commands)
    code = f"""
import sys
from pdm2learn.cli import main
for argv in [[]] + [[name] for name in {commands!r}]:
    try:
        main([*argv, "--help"])
    except SystemExit as exc:
        assert exc.code == 0, (argv, exc.code)
print(" ".join(sorted(sys.modules)))
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, timeout=60, check=True)  # fmt: skip
    loaded = done.stdout.splitlines()[-1].split()
    assert "usage: pdm2 surface-angle" in done.stdout
    heavy = [m for m in loaded if m.split(".")[0] in HEAVY]
    stages = [m for m in loaded if m.startswith("pdm2learn.")
              and not m.startswith("pdm2learn.cli")]  # fmt: skip
    assert heavy == [] and stages == []


def test_no_stage_imports_the_command_line():
    import ast
    from pathlib import Path

    package = Path(pdm2learn.__file__).parent
    importers = []
    for path in package.rglob("*.py"):
        if path.parent.name == "cli":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [getattr(node, "module", None) or ""]
            names += [alias.name for alias in getattr(node, "names", [])]
            if isinstance(node, ast.Import | ast.ImportFrom) and any(
                name.startswith("pdm2learn.cli") for name in names
            ):
                importers.append(path.relative_to(package).as_posix())
    assert importers == []
    assert list(package.rglob("_cli.py")) == []


def test_version_is_the_package_version(capsys):
    with pytest.raises(SystemExit) as excinfo:
        main(["--version"])
    assert excinfo.value.code == 0
    assert capsys.readouterr().out == f"pdm2 {pdm2learn.__version__}\n"


def test_choice_names_are_the_library_names():
    from pdm2learn.cli._names import (
        MATERIAL_SET_NAMES,
        OBJECT_NAMES,
        PLAN_NAMES,
        SCENE_NAMES,
    )
    from pdm2learn.datasets import MATERIAL_SETS
    from pdm2learn.datasets._objects import OBJECTS
    from pdm2learn.hardware._plans import PLANS
    from pdm2learn.simulation import SCENES

    assert OBJECT_NAMES == tuple(OBJECTS)
    assert MATERIAL_SET_NAMES == tuple(sorted(MATERIAL_SETS))
    assert SCENE_NAMES == SCENES and PLAN_NAMES[: len(PLANS)] == PLANS


def _bracketed(line):
    """The numbers of ``[ a ± s;  b ± s; ... ]``, without their σ."""
    inside = line.split("[")[1].split("]")[0]
    return [float(v.split("±")[0]) for v in inside.split(";")]


def test_calibrate_reports_estimates_beside_the_truth(capsys):
    assert main(["calibrate", "--virtual", "--fs", "5e6", "--seed", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "Calibration of the virtual rig (estimate ± 1σ / hidden truth)"
    rows = {line.split()[0]: i for i, line in enumerate(lines) if "[" in line}
    for name, tolerance in [("v", 0.01), ("n", 0.01), ("X_R", 0.2)]:  # -, -, mm
        estimate = _bracketed(lines[rows[name]])
        truth = _bracketed(lines[rows[name] + 1])
        assert lines[rows[name] + 1].startswith("  truth")
        np.testing.assert_allclose(estimate, truth, atol=tolerance)


@pytest.mark.slow
def test_reconstruct_exports_the_points(tmp_path, capsys):
    path = tmp_path / "apple.csv"
    argv = ["reconstruct", "--virtual", "--object", "apple", "--fs", "5e6",
            "--output", str(path)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    us = next(line for line in out.splitlines() if line.startswith("  US:"))
    n_points, error = int(us.split()[1]), float(us.split()[4])  # "N points, error E"
    assert n_points == 120 and error < 0.1  # mm, the apple's contour
    axis = next(line for line in out.splitlines() if "calibrated axis" in line)
    axis_std = float(axis.split("± ")[1].split()[0])  # mm, 1σ at the apple's height
    assert 0.0 < axis_std < 0.25 and error <= 0.03 + 2 * axis_std
    assert f"points: {path}" in out
    assert len(path.read_text().splitlines()) > n_points


def test_scan_emulated_plan_file(tmp_path, capsys):
    from pdm2learn.datasets import load_scan
    from pdm2learn.hardware import ScanPlan

    plan = ScanPlan.calibration(tip_depths=(7.0,), tip_span=0.1, tip_step=0.1,
                                edge_rows=1, row_span=0.1, row_step=0.1,
                                angles=[0.0])  # fmt: skip
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(plan.to_json())
    out = tmp_path / "cal.h5"
    assert main(["scan", "--emulate", "--plan-file", str(plan_file), "--n-samples",
                 "500", "-o", str(out)]) == 0  # fmt: skip
    printed = capsys.readouterr()
    assert "ScanPlan('calibration', 6 points) on the emulated source: 6 shots" in (
        printed.err
    )
    assert printed.out.startswith(f"6/6 shots in {out}; 0 frame(s) lost")
    data = load_scan(out)
    assert len(data.waveforms) == 6
    assert list(data.shots.kind) == ["tip"] * 4 + ["edge"] * 2
    data.file.close()


def test_scan_calibration_plan_is_the_protocol(monkeypatch, capsys):
    from pdm2learn.hardware import Scanner, ScanPlan

    def refused(self, plan, path, **kwargs):
        raise ValueError(f"{plan!r}")  # stop before the rig moves

    monkeypatch.setattr(Scanner, "acquire", refused)
    argv = ["scan", "--emulate", "--plan", "calibration", "--angles", "0", "-o", "c.h5"]
    assert main(argv) == 1
    protocol = ScanPlan.calibration(angles=[0.0])
    assert f"scan not started: {protocol!r}" in capsys.readouterr().err


def test_scan_interruption_says_what_the_file_holds(tmp_path, capsys, monkeypatch):
    from pdm2learn.datasets import make_object_scan, save_scan
    from pdm2learn.hardware import RigDisconnected, Scanner

    out = tmp_path / "scan.h5"
    argv = ["scan", "--emulate", "--angles", "0:360:90", "--n-samples", "500", "-o",
            str(out)]  # fmt: skip

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(Scanner, "acquire", interrupted)
    assert main(argv) == 130
    assert f"interrupted; no shot was recorded; {out} was not created." in (
        capsys.readouterr().err
    )

    def unplugged(*args, **kwargs):
        save_scan(out, make_object_scan(n_angles=3, random_state=0))  # 3 shots
        raise RigDisconnected("the sensor port went away")

    monkeypatch.setattr(Scanner, "acquire", unplugged)
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "scan stopped: the sensor port went away" in err
    assert (f"{out} holds 3 of 4 shots, every one completed; continue with the "
            "same command and --resume.") in err  # fmt: skip
    # A file that holds no shot is not offered for --resume.
    monkeypatch.setattr(Scanner, "acquire", interrupted)
    out.write_bytes(b"")
    assert main([*argv, "--resume"]) == 130
    err = capsys.readouterr().err
    assert f"{out} exists but cannot be read as a scan file" in err
    assert "--resume" not in err.split("interrupted;")[1]


def test_a_missing_file_is_one_line_without_a_traceback(tmp_path, capsys):
    missing = tmp_path / "plan.json"
    argv = ["scan", "--emulate", "--plan-file", str(missing), "-o",
            str(tmp_path / "s.h5")]  # fmt: skip
    assert main(argv) == 1
    assert capsys.readouterr().err == (
        f"pdm2 scan: error: No such file or directory: {missing}\n"
    )


def test_a_user_sees_the_error_line_and_the_exit_status():
    done = _run_pdm2("simulate", "materials", "-o", "daily.h5")
    assert done.returncode == 2 and done.stdout == ""
    lines = done.stderr.splitlines()
    assert lines[0].startswith("usage: pdm2 simulate [-h] [--debug]")
    assert "Traceback" not in done.stderr
    assert lines[-1] == (
        "pdm2 simulate: error: the materials dataset writes a .ts file; got "
        "'daily.h5': name the output e.g. daily.ts."
    )


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["scan", "--angles", "0:360:0", "-o", "s.h5"], 2,
         "pdm2 scan: error: argument --angles: the step must be a finite number "
         "other than 0, got '0:360:0'"),
        (["scan", "--z", "40,high", "-o", "s.h5"], 2,
         "pdm2 scan: error: argument --heights/--z: must be start:stop:step or numbers "
         "separated by commas, got '40,high'"),
        (["scan", "--xs", "10:0:5", "-o", "s.h5"], 2,
         "pdm2 scan: error: argument --xs: gives no values, got '10:0:5'"),
        (["scan", "-o", "s.h5"], 2,
         "pdm2 scan: error: give --emulate, or both --motion PORT and --sensor PORT"),
        (["simulate", "materials", "-o", "m.h5"], 2,
         "pdm2 simulate: error: the materials dataset writes a .ts file; got 'm.h5'"),
        (["emulate", "--faults", '{"corrupt": 0.1}'], 2,
         "pdm2 emulate: error: --faults has no 'corrupt'; the faults are "
         "corrupt_rx, corrupt_tx,"),
        (["emulate", "--faults", "corrupt"], 2,
         "pdm2 emulate: error: argument --faults: must be a JSON object, got "
         "'corrupt'"),
        (["scan", "--emulate", "--turntable", "[1]", "-o", "s.h5"], 2,
         "pdm2 scan: error: argument --turntable: must be a JSON object, got "
         "'[1]'"),
    ],
)  # fmt: skip
def test_bad_arguments_are_one_line_without_a_traceback(argv, code, message, capsys):
    try:
        status = main(argv)
    except SystemExit as exc:  # refused by argparse while parsing
        status = exc.code
    assert status == code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert lines[-1].startswith(message)
    if code == 2:
        assert lines[0].startswith(f"usage: pdm2 {argv[0]} ")


def test_library_errors_are_reported_by_kind(monkeypatch, capsys):
    import pdm2learn.plugins
    from pdm2learn.datasets import ScanFileDamaged, ScanFileInUse
    from pdm2learn.hardware import RigError

    def raising(exc):
        def describe(stage):
            raise exc

        return describe

    for exc, code, message in [
        (ScanFileDamaged("rows 1 fail their checksum"), 1,
         "pdm2 plugins: error: rows 1 fail their checksum\n"),
        (ScanFileInUse("s.h5 is open in another program"), 1,
         "pdm2 plugins: error: s.h5 is open in another program\n"),
        (RigError("no reply\nfrom the board"), 1,
         "pdm2 plugins: error: no reply from the board\n"),
        (KeyboardInterrupt(), 130, "\npdm2 plugins: interrupted\n"),
    ]:  # fmt: skip
        monkeypatch.setattr(pdm2learn.plugins, "describe", raising(exc))
        assert main(["plugins"]) == code
        assert capsys.readouterr().err == message


def test_an_unexpected_error_asks_for_a_report(monkeypatch, capsys):
    import pdm2learn.plugins

    def broken(stage):
        return {}["missing"]

    monkeypatch.setattr(pdm2learn.plugins, "describe", broken)
    assert main(["plugins"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("pdm2 plugins: internal error: KeyError: 'missing'\n")
    assert "please report it with the traceback that `pdm2 --debug plugins" in err


def test_debug_raises_for_developers(tmp_path, monkeypatch):
    argv = ["scan", "--emulate", "--plan-file", str(tmp_path / "none.json"), "-o",
            str(tmp_path / "s.h5")]  # fmt: skip
    with pytest.raises(FileNotFoundError):
        main(["--debug", *argv])
    with pytest.raises(FileNotFoundError):
        main([*argv, "--debug"])
    assert main(argv) == 1
    monkeypatch.setenv("PDM2_DEBUG", "1")
    with pytest.raises(FileNotFoundError):
        main(argv)


def test_progress_bar_rate_time_left_and_one_line_per_tenth(monkeypatch):
    import io

    from pdm2learn.cli import _progress

    clock = iter(np.arange(0.0, 100.0, 2.0))  # each report 2 s after the last
    monkeypatch.setattr(_progress.time, "monotonic", lambda: float(next(clock)))
    log = io.StringIO()  # not a terminal: one line per tenth
    bar = _progress.Progress(stream=log, label="cv", unit="folds", width=10)
    for done in range(1, 21):
        bar(done, 20)
    lines = log.getvalue().splitlines()
    assert len(lines) == 11  # 1/20, then every tenth (2/20, 4/20, ... 20/20)
    assert lines[0] == "cv [..........] 1/20 folds    ... folds/s   ... s left"
    # 3 folds after the first in 6 s: 0.5 folds/s, 16 left: 32 s.
    assert lines[2] == "cv [##........] 4/20 folds  0.500 folds/s    32 s left"
    assert lines[-1].startswith("cv [##########] 20/20 folds")

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen = Terminal()
    bar = _progress.Progress(stream=screen, unit="trials", width=4, interval=0.0)
    for done in (1, 2):
        bar(done, 2)
    assert screen.getvalue().count("\r") == 2 and screen.getvalue().endswith("\n")
