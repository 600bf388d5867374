"""What a lab expects of the package: the MIT license README and pyproject state, a citation
file for the paper and the software, a changelog, ``py.typed`` shipped in the wheel with a type
check of ``src/`` that passes (mypy, configured in pyproject.toml, its baseline exact), and an
API reference built from the docstrings (mkdocs + mkdocstrings) with warnings as errors and no
network."""

from __future__ import annotations

import json
import os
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
def test_the_wheel_ships_py_typed_the_license_and_the_compiled_loops(tmp_path):
    """The wheel built from the sources (not from an editable install's extension) holds py.typed,
    the license and, where HRCOPT_REQUIRE_AOT=1 (CI, with a C compiler), the Bayes-adaptive
    robot's loops compiled ahead of time (setup.py)."""
    source = tmp_path / "source"  # a copy: building writes build/ and an egg-info beside the sources
    shutil.copytree(ROOT / "src", source / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "_aot_*"))
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, source / name)
    result = subprocess.run([sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "-q", "-w", str(tmp_path)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    (wheel,) = tmp_path.glob("hrcopt-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "hrcopt/py.typed" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    if os.environ.get("HRCOPT_REQUIRE_AOT") == "1":
        assert any(n.startswith("hrcopt/sim/_aot_bayes_kernels.") and n.endswith(".so") for n in names), names


@pytest.mark.slow
def test_the_type_check_of_src_passes(tmp_path):
    result = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "cache")], cwd=ROOT,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert re.search(r"^Success: no issues found in \d+ source files$", result.stdout, re.M), result.stdout
    configured = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert configured["files"] == ["src"]


def _toml_table(header: str, table: dict) -> str:
    """A TOML table of strings, booleans and lists of strings (JSON writes them as TOML does)."""
    return f"{header}\n" + "".join(f"{key} = {json.dumps(value)}\n" for key, value in table.items())


@pytest.mark.slow
def test_the_type_check_baseline_disables_exactly_the_codes_mypy_reports(tmp_path):
    """Each module of the baseline (pyproject's per-module disable_error_code) lists the error
    codes mypy reports in it without the baseline, no more (no stale entry: mypy flags none
    itself) and no fewer; a module with none is not in it."""
    configured = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    baseline: dict[str, set[str]] = {}
    for override in configured["overrides"]:
        for module in override["module"] if "disable_error_code" in override else ():
            baseline[module] = set(override["disable_error_code"])
    bare = tmp_path / "mypy.toml"  # the configuration without the baseline
    kept = [o for o in configured["overrides"] if "disable_error_code" not in o]
    bare.write_text(_toml_table("[tool.mypy]", {k: v for k, v in configured.items() if k != "overrides"})
                    + "".join(_toml_table("[[tool.mypy.overrides]]", o) for o in kept))
    result = subprocess.run([sys.executable, "-m", "mypy", "--config-file", str(bare), "--cache-dir", str(tmp_path / "cache")],
                            cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert "error:" in result.stdout, result.stdout[-4000:] + result.stderr[-2000:]
    reported: dict[str, set[str]] = {}
    for path, code in re.findall(r"^src/(\S+?)\.py:\d+: error: .*\[([a-z-]+)\]$", result.stdout, re.M):
        reported.setdefault(path.removesuffix("/__init__").replace("/", "."), set()).add(code)
    stale = {m: sorted(codes - reported.get(m, set())) for m, codes in baseline.items() if codes - reported.get(m, set())}
    missing = {m: sorted(codes - baseline.get(m, set())) for m, codes in reported.items() if codes - baseline.get(m, set())}
    assert (stale, missing) == ({}, {}), f"stale baseline entries {stale}; codes reported outside it {missing}"


def _offline() -> list[str]:
    """A command prefix that runs without a network (a new network namespace), where the
    machine allows one; nothing otherwise."""
    unshare = shutil.which("unshare")
    if unshare and subprocess.run([unshare, "--net", "true"], capture_output=True).returncode == 0:
        return [unshare, "--net"]
    return []


@pytest.mark.slow
def test_the_api_reference_builds_from_the_docstrings_strict_and_offline(tmp_path):
    site = tmp_path / "site"
    result = subprocess.run([*_offline(), sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(site)],
                            cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]
    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    pages = [next(iter(entry.values())) for entry in config["nav"]]
    for page in pages:
        assert (site / page.replace(".md", "") / "index.html").is_file() or page == "index.md", page
    # every subpackage of hrcopt has its page, and the pages carry the docstrings
    packages = sorted(p.parent.name for p in (ROOT / "src" / "hrcopt").glob("*/__init__.py") if p.parent.name != "cli")
    assert {f"{name}.md" for name in packages} <= set(pages)
    core = (site / "core" / "index.html").read_text()
    assert "DecisionFunction" in core and "Eq. 6" in core
    study = (site / "study" / "index.html").read_text()
    assert "fit_study" in study and "Fit the human model of <code>data</code>" in " ".join(study.split())
