"""The licence, the citation file and the changelog agree with the package."""

import tomllib
from pathlib import Path

import yaml

import pdm2learn

ROOT = Path(__file__).resolve().parents[1]


def test_the_licence_file_is_the_declared_licence():
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert declared["license"] == "BSD-3-Clause"
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("BSD 3-Clause License")
    assert "Copyright (c) 2026, The pdm2learn developers" in text


def test_the_citation_file_names_this_version_and_the_paper():
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["cff-version"] == "1.2.0"
    assert citation["version"] == pdm2learn.__version__
    assert citation["license"] == "BSD-3-Clause"
    paper = citation["preferred-citation"]
    assert paper["title"].startswith("A Fingertip Sensor and Algorithms")
    assert [a["family-names"] for a in paper["authors"]] == [
        "Fang", "Wang", "Guo", "Zou", "Song",
    ]  # fmt: skip


def test_the_changelog_has_an_unreleased_section_while_in_development():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert text.startswith("# Changelog")
    assert pdm2learn.__version__.endswith(".dev0")
    assert "## [Unreleased]" in text
