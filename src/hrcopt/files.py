"""Files: writing results so that a crash or an interrupt never leaves a half-written one (the
content goes to a temporary file in the same folder, which is then renamed over the target:
an atomic replacement on POSIX file systems); a folder of results written as a whole (into a
temporary sibling folder renamed into place once complete, with a manifest of its files), so
that an interrupted re-run never leaves the old run's files beside the new run's; and reading
a user's text file with one clear error for each way it can fail."""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from hrcopt.errors import HrcoptError

__all__ = ["MANIFEST", "GrowingFile", "NewFolder", "OutputFolderError", "atomic_write", "check_replaceable", "read_text",
           "whole_folder"]

#: The file that marks a folder written complete by :func:`whole_folder` (the list of its files).
MANIFEST = ".hrcopt-folder.json"


class OutputFolderError(HrcoptError):
    """A results folder that cannot be replaced as a whole (it holds files hrcopt did not write)."""


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary path in ``path``'s folder, then rename it to ``path``.
    The file is created as ``open()`` creates one, mode 0666 less the user's umask (0644 under
    umask 022), so that whoever may read the user's other files may read it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    file = GrowingFile(path)
    try:
        write(file.tmp)
        return file.keep()
    except BaseException:
        file.discard()
        raise


class GrowingFile:
    """A file written over a long time (a session's recording): the content goes to
    :attr:`tmp`, a new file beside ``path``, which :meth:`keep` renames to ``path`` once the
    writer has completed it (also after the session stopped on an error: what it recorded is
    kept) and :meth:`discard` removes (the writer could not complete it). ``path`` never holds a
    half-written file."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.tmp = _new_file(self.path)

    def keep(self) -> Path:
        os.replace(self.tmp, self.path)
        return self.path

    def discard(self) -> None:
        try:
            os.unlink(self.tmp)
        except FileNotFoundError:
            pass


def _new_file(path: Path) -> Path:
    """A new empty file beside ``path``, ``.<name>.<random>.tmp``, created with mode 0666 less
    the umask (``tempfile.mkstemp`` would make it 0600 whatever the umask)."""
    return _new_name(path, lambda tmp: os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)))


def check_replaceable(path: str | Path) -> Path:
    """``path`` as a folder :func:`whole_folder` may replace: new, empty, or written complete by it
    before (its manifest); otherwise :class:`OutputFolderError` naming the folder and what it
    holds (a folder of the user's own files is never deleted)."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise OutputFolderError(f"{str(target)!r} is an existing file; expected a folder (new or existing)")
    if not target.exists():
        return target
    here = Path.cwd().resolve()
    if target.resolve() == here or target.resolve() in here.parents:
        raise OutputFolderError(f"{str(target)!r} is the current folder or holds it; a results folder is replaced as a whole, "
                                "give a folder of its own (e.g. results)")
    held = sorted(p.name for p in target.iterdir())
    if held and MANIFEST not in held:
        shown = ", ".join(held[:3]) + (", ..." if len(held) > 3 else "")
        raise OutputFolderError(f"{str(target)!r} holds files that hrcopt did not write as one folder ({shown}); a results folder "
                                "is replaced as a whole: give a new or empty folder, or one an earlier hrcopt run wrote")
    return target


@dataclass(frozen=True)
class NewFolder:
    """The temporary folder ``path`` that :func:`whole_folder` renames to ``target``."""

    path: Path
    target: Path

    def final(self, paths: Iterable[Path]) -> list[Path]:
        """Where ``paths`` (files in :attr:`path`) are once the folder is in place."""
        return [self.target / Path(p).relative_to(self.path) for p in paths]


@contextmanager
def whole_folder(path: str | Path) -> Iterator[NewFolder]:
    """Write a results folder as a whole: the body writes into ``.path`` (a new sibling folder of
    ``path``, created with the user's umask); when it ends, a manifest (:data:`MANIFEST`) lists
    the files and the folder replaces ``path`` (the old one renamed aside, then deleted); if it
    raises (an error, Ctrl-C), the new folder is deleted and ``path`` is left as it was.
    ``path`` is checked first by :func:`check_replaceable`."""
    target = check_replaceable(path)
    if target.is_symlink():
        target = target.resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    new = NewFolder(_new_name(target, lambda p: os.mkdir(p, 0o777)), target)
    try:
        yield new
        files = sorted(p.relative_to(new.path).as_posix() for p in new.path.rglob("*") if p.is_file())
        atomic_write(new.path / MANIFEST, lambda p: p.write_text(json.dumps({"complete": True, "files": files}, indent=2) + "\n",
                                                                  encoding="utf-8"))
        if target.exists():
            old = _new_name(target, lambda p: os.rename(target, p))
            try:
                os.rename(new.path, target)
            except BaseException:
                os.rename(old, target)
                raise
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(new.path, target)
    except BaseException:
        shutil.rmtree(new.path, ignore_errors=True)
        raise


def _new_name(path: Path, make: Callable[[Path], object]) -> Path:
    """``make(name)`` for a new name ``.<name>.<random>.tmp`` beside ``path``; the name."""
    import secrets  # here: it imports hashlib and random, which a command that writes nothing does not need

    for _ in range(100):
        name = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            make(name)
        except FileExistsError:
            continue
        return name
    raise FileExistsError(f"{path.parent}: cannot create a temporary name beside {path.name}: every name tried exists")


def read_text(path: str | Path, error: type[Exception], missing: str, formats: str) -> str:
    """The UTF-8 text of the file ``path``; otherwise ``error`` with one line that names the file:
    ``missing`` when there is none, the system's reason when it cannot be read, and the text
    ``formats`` expected (e.g. "TOML") when it is not UTF-8."""
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: {missing}") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the file: {exc.strerror}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: expected a UTF-8 text file ({formats})") from None
