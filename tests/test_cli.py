"""The ``pdm2`` command line: the demo and the plugin listing."""

import numpy as np
import pytest

from pdm2learn.cli import main


def test_demo_prints_the_summary_and_writes_figures(tmp_path, capsys):
    assert main(["demo", "--output-dir", str(tmp_path)]) == 0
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
