"""hrcopt.files: a user's text file read with one clear error for each way it can fail."""

from __future__ import annotations

import os

import pytest

from hrcopt.errors import ScenarioError
from hrcopt.files import atomic_write, read_text


def test_read_text_names_the_file_and_what_went_wrong(tmp_path):
    good = tmp_path / "good.toml"
    good.write_text("name = 'ü'\n", encoding="utf-8")
    assert read_text(good, ScenarioError, "no such file", "TOML") == "name = 'ü'\n"
    with pytest.raises(ScenarioError, match=r"missing\.toml: no such file \(make one\)$"):
        read_text(tmp_path / "missing.toml", ScenarioError, "no such file (make one)", "TOML")
    latin = tmp_path / "latin.toml"
    latin.write_bytes("name = 'é'".encode("latin-1"))
    with pytest.raises(ScenarioError, match=r"latin\.toml: expected a UTF-8 text file \(TOML\)$"):
        read_text(latin, ScenarioError, "no such file", "TOML")
    with pytest.raises(ScenarioError, match=r": cannot read the file: Is a directory$"):
        read_text(tmp_path, ScenarioError, "no such file", "TOML")


def test_atomic_write_leaves_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write(target, lambda p: p.write_text("first"))

    def fail(p):
        p.write_text("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        atomic_write(target, fail)
    assert target.read_text() == "first" and os.listdir(tmp_path) == ["out.txt"]
