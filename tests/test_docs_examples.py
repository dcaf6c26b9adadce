"""Every Python example in the README and the docs runs, without a warning.

Blocks of other languages (shell, tables, formulas) are not Python and are
left alone. The plugin READMEs' examples need their packages installed:
``tests/test_plugin_packages.py`` installs them and runs those there.
"""

from pathlib import Path

import pytest

from tests.conftest import python_blocks

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")])


# The user guide's pages, each with an example a reader can run.
GUIDE_PAGES = [
    "ranging.md", "rectification.md", "classification.md", "calibration.md",
    "reconstruction.md", "hardware.md", "physics.md", "workflow.md", "shots.md",
    "protocol.md", "experiments.md", "interop.md",
]  # fmt: skip


def test_the_examples_are_found():
    blocks = {p.name: python_blocks(p) for p in DOCUMENTS}
    assert blocks["README.md"], "the README shows how to use the package"
    for page in GUIDE_PAGES:
        assert blocks[page], f"docs/{page} has no example"


@pytest.mark.parametrize(
    "path",
    [p for p in DOCUMENTS if python_blocks(p)],
    ids=lambda p: p.relative_to(ROOT).as_posix(),
)
def test_examples_run(path, run_examples):
    run_examples(path)
