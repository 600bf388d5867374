"""What a lab expects of the package: the MIT license README and pyproject state, a citation
file for the paper and the software, a changelog, and ``py.typed`` shipped in the wheel."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_the_license_file_is_the_mit_license_pyproject_names():
    text = (ROOT / "LICENSE").read_text()
    assert PROJECT["license"] == "MIT" and PROJECT["license-files"] == ["LICENSE"]
    assert text.startswith("MIT License\n") and "Permission is hereby granted, free of charge" in text
    assert "Code: MIT ([LICENSE](LICENSE))" in (ROOT / "README.md").read_text()


def test_the_citation_file_cites_the_paper_and_the_software():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == PROJECT["version"] and cff["license"] == PROJECT["license"]
    paper = cff["preferred-citation"]
    assert paper["type"] == "article" and paper["journal"] == "Frontiers in Robotics and AI"
    assert (paper["volume"], paper["start"], paper["year"]) == (8, 736644, 2021)
    assert paper["doi"] == "10.3389/frobt.2021.736644"
    assert [a["family-names"] for a in paper["authors"]] == ["Hani Daniel Zakaria", "Lengagne", "Corrales Ramón", "Mezouar"]
    # the title README cites
    readme = " ".join((ROOT / "README.md").read_text().split())
    title = " ".join(paper["title"].split())
    assert f"*{title}.* Frontiers in Robotics and AI 8:736644, 2021" in readme.replace("> ", "")


def test_the_changelog_names_the_version():
    text = (ROOT / "CHANGELOG.md").read_text()
    assert text.startswith("# Changelog\n") and "## [Unreleased]" in text
    assert re.search(rf"^## \[{re.escape(PROJECT['version'])}\]", text, re.M)


def test_py_typed_is_package_data():
    assert (ROOT / "src" / "hrcopt" / "py.typed").is_file()
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["hrcopt"]
    assert "py.typed" in patterns


@pytest.mark.slow
def test_the_wheel_ships_py_typed_and_the_license(tmp_path):
    source = tmp_path / "source"  # a copy: building writes build/ and an egg-info beside the sources
    shutil.copytree(ROOT / "src", source / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, source / name)
    result = subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "-q", "-w", str(tmp_path)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    (wheel,) = tmp_path.glob("hrcopt-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "hrcopt/py.typed" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
