"""The documentation builds with Sphinx without a warning, and its API
reference covers every public subpackage."""

import os
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import pdm2learn

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# Internal layers: the console script documents itself (pdm2 --help).
NOT_IN_THE_REFERENCE = {"cli"}


def _conf():
    namespace = {}
    exec(compile((DOCS / "conf.py").read_text(), "conf.py", "exec"), namespace)
    return namespace


def test_the_reference_lists_every_public_subpackage():
    public = {
        m.name
        for m in pkgutil.iter_modules(pdm2learn.__path__)
        if not m.name.startswith("_")
    }
    assert set(_conf()["PUBLIC_MODULES"]) == public - NOT_IN_THE_REFERENCE


def test_a_module_page_lists_its_all():
    page = _conf()["module_page"]("exceptions")
    assert page.startswith("pdm2learn.exceptions\n")
    for name in pdm2learn.exceptions.__all__:
        assert f"   {name}\n" in page


@pytest.mark.slow
def test_sphinx_builds_the_docs_without_warnings(tmp_path):
    # A copy, so that the pages generated from the package stay out of the tree.
    source = tmp_path / "docs"
    shutil.copytree(DOCS, source, ignore=shutil.ignore_patterns("_build", "api"))
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         str(source), str(tmp_path / "html")],
        capture_output=True, text=True, env=env,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr[-4000:]
    html = tmp_path / "html"
    assert (html / "index.html").exists()
    generated = html / "api" / "generated"
    assert (generated / "pdm2learn.tof.CrossCorrelationToF.html").exists()
