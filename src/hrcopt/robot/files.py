"""The robot's files: camera images, and the JSON documents it reads and writes (a perceived
state, a camera calibration, the truth of rendered scenes). A document is written atomically
(:func:`hrcopt.files.atomic_write`: no half-written file); each way a file can fail to read is
one :class:`PerceptionError` naming the file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrcopt.errors import HrcoptError
from hrcopt.files import atomic_write

__all__ = ["PerceptionError", "read_image", "read_json", "write_json"]


class PerceptionError(HrcoptError):
    """An image or a state file that cannot be used (unreadable, wrong puzzle, not exact...)."""


def read_image(path: str | Path) -> np.ndarray:
    """An image file as a BGR array (OpenCV reads PNG, JPEG, ...)."""
    import cv2

    path = Path(path)
    if not path.is_file():
        raise PerceptionError(f"no image file {str(path)!r}")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise PerceptionError(f"{str(path)!r} is not an image OpenCV can read (PNG, JPEG, ...)")
    return image


def write_json(path: str | Path, document: object) -> Path:
    """Write ``document`` as indented JSON, atomically, into an existing directory."""
    path = Path(path)
    if not path.parent.is_dir():
        raise PerceptionError(f"the directory of {str(path)!r} does not exist")
    text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def read_json(path: str | Path, what: str) -> dict:
    """The JSON object of the file ``path`` (``what`` names it in the errors: "state file"...)."""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except OSError as exc:
        raise PerceptionError(f"cannot read {what} {str(path)!r}: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise PerceptionError(f"{what} {str(path)!r} is not valid JSON: {exc}") from None
    if not isinstance(doc, dict):
        raise PerceptionError(f"{what} {str(path)!r} must hold a JSON object, got {type(doc).__name__}")
    return doc
