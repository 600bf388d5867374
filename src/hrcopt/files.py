"""Files: writing results so that a crash or an interrupt never leaves a half-written one (the
content goes to a temporary file in the same folder, which is then renamed over the target:
an atomic replacement on POSIX file systems), and reading a user's text file with one clear
error for each way it can fail."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "read_text"]


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary path in ``path``'s folder, then rename it to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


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
