"""hrcopt.files: a user's text file read with one clear error for each way it can fail; results
written atomically, created with the user's umask."""

from __future__ import annotations

import os

import pytest

from hrcopt.errors import ScenarioError
from hrcopt.files import GrowingFile, atomic_write, read_text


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


def test_a_growing_file_is_written_beside_its_target_and_takes_its_place_only_when_kept(tmp_path):
    target = tmp_path / "session.mcap"
    target.write_text("the last session")
    file = GrowingFile(target)
    assert file.tmp.parent == tmp_path and file.tmp.name.startswith(".session.mcap.") and file.tmp.name.endswith(".tmp")
    with file.tmp.open("w") as out:
        out.write("half of a session")
        out.flush()
        assert target.read_text() == "the last session"  # the target never holds what is still being written
    assert file.keep() == target and target.read_text() == "half of a session"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["session.mcap"]
    broken = GrowingFile(target)
    broken.tmp.write_text("a file its writer could not complete")
    broken.discard()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["session.mcap"] and target.read_text() == "half of a session"


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_atomic_write_creates_the_file_with_the_users_umask(tmp_path, umask, mode):
    """As open() creates a file: mode 0666 less the umask, whether the writer opens the path or
    replaces it (a library that writes a new file over it), and over an old file of another mode."""
    old = os.umask(umask)
    try:
        target = atomic_write(tmp_path / "out.txt", lambda p: p.write_text("first"))
        assert os.stat(target).st_mode & 0o777 == mode
        os.chmod(target, 0o400)
        atomic_write(target, lambda p: (p.unlink(), p.write_text("second")))
        assert os.stat(target).st_mode & 0o777 == mode and target.read_text() == "second"
    finally:
        os.umask(old)
    assert os.listdir(tmp_path) == ["out.txt"]


def test_a_command_writes_its_output_file_with_the_users_umask(tmp_path):
    """A command's output (hrcopt export-efg --output) under umask 022: readable by the group
    and others (0644), not 0600."""
    import subprocess
    import sys

    out = tmp_path / "c2.efg"
    result = subprocess.run([sys.executable, "-m", "hrcopt.cli.main", "export-efg", "assembly_c2", "--output", str(out)],
                            capture_output=True, text=True, timeout=120, preexec_fn=lambda: os.umask(0o022))
    assert result.returncode == 0, result.stderr
    assert os.stat(out).st_mode & 0o777 == 0o644 and out.read_text().startswith("EFG 2 R")


def test_whole_folder_replaces_an_earlier_run_and_keeps_it_when_interrupted(tmp_path):
    """A re-run replaces the whole folder (no file of the old run is left beside the new run's);
    an interrupted one (Ctrl-C: KeyboardInterrupt) leaves the old run as it was, nothing beside it."""
    import json

    from hrcopt.files import MANIFEST, whole_folder

    out = tmp_path / "results"
    with whole_folder(out) as new:
        (new.path / "tables").mkdir()
        (new.path / "tables" / "a.csv").write_text("old")
        (new.path / "index.md").write_text("old index")
        assert not out.exists()  # nothing in place before the run is complete
    assert json.loads((out / MANIFEST).read_text()) == {"complete": True, "files": ["index.md", "tables/a.csv"]}
    with pytest.raises(KeyboardInterrupt):
        with whole_folder(out) as new:
            (new.path / "tables").mkdir()
            (new.path / "tables" / "a.csv").write_text("new")
            raise KeyboardInterrupt
    assert (out / "tables" / "a.csv").read_text() == "old" and (out / "index.md").read_text() == "old index"
    assert sorted(os.listdir(tmp_path)) == ["results"]
    with whole_folder(out) as new:
        (new.path / "b.csv").write_text("new")
        assert new.final([new.path / "b.csv"]) == [out / "b.csv"]
    assert sorted(os.listdir(out)) == [MANIFEST, "b.csv"] and sorted(os.listdir(tmp_path)) == ["results"]


def test_whole_folder_never_replaces_a_folder_of_the_users_own_files(tmp_path, monkeypatch):
    from hrcopt.files import MANIFEST, OutputFolderError, whole_folder

    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    with pytest.raises(OutputFolderError, match=r"mine' holds files that hrcopt did not write as one folder \(notes\.txt\)"):
        with whole_folder(mine):
            pass
    assert os.listdir(mine) == ["notes.txt"] and sorted(os.listdir(tmp_path)) == ["mine"]
    monkeypatch.chdir(mine)
    (mine / "notes.txt").unlink()
    with pytest.raises(OutputFolderError, match="is the current folder or holds it"):
        with whole_folder("."):
            pass
    monkeypatch.chdir(tmp_path)
    for folder in (tmp_path / "new", mine):  # a new folder, and an empty one (mine, now), are fine
        with whole_folder(folder) as new:
            (new.path / "x").write_text("x")
        assert sorted(os.listdir(folder)) == [MANIFEST, "x"] and (folder / "x").read_text() == "x"
