"""Files: writing results so that a crash or an interrupt never leaves a half-written one (the
content goes to a temporary file in the same folder, which is then renamed over the target:
an atomic replacement on POSIX file systems), and reading a user's text file with one clear
error for each way it can fail."""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "read_text"]


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary path in ``path``'s folder, then rename it to ``path``.
    The file is created as ``open()`` creates one, mode 0666 less the user's umask (0644 under
    umask 022), so that whoever may read the user's other files may read it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _new_file(path)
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


def _new_file(path: Path) -> Path:
    """A new empty file beside ``path``, ``.<name>.<random>.tmp``, created with mode 0666 less
    the umask (``tempfile.mkstemp`` would make it 0600 whatever the umask)."""
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(f"{path.parent}: cannot create a temporary file beside {path.name}: every name tried exists")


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
