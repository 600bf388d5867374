"""Cube colours and the text on them (WCAG 2.1): a colour is ``#rrggbb`` (or ``#rgb``); the
label drawn on a cube is black or white, whichever contrasts more with the cube, and that
contrast is at least 4.5:1 (level AA for normal text) for every colour.

The relative luminance of an sRGB colour and the contrast ratio (L1 + 0.05) / (L2 + 0.05)
are WCAG 2.1's definitions. The worst case of the better of black and white is a colour of
luminance sqrt(0.0525 * 1.05) - 0.05 = 0.1791, where both give 4.58:1, so the check in
:func:`check_colour` guards the arithmetic rather than the palette."""

from __future__ import annotations

import re
from functools import lru_cache

from hrcopt.core.memo import register_cache
from hrcopt.errors import ScenarioError

#: WCAG 2.1 level AA for normal text
MIN_CONTRAST = 4.5
BLACK, WHITE = "#000000", "#ffffff"
_HEX = re.compile(r"^#(?:[0-9a-fA-F]{3}|[0-9a-fA-F]{6})$")


def _rgb(colour: str) -> tuple[float, float, float]:
    digits = colour[1:]
    if len(digits) == 3:
        digits = "".join(d * 2 for d in digits)
    return tuple(int(digits[i:i + 2], 16) / 255 for i in (0, 2, 4))  # type: ignore[return-value]


@lru_cache(maxsize=4096)
def relative_luminance(colour: str) -> float:
    """WCAG 2.1 relative luminance of ``#rrggbb`` (0 black ... 1 white); remembered per
    colour (a session's state shows each cube's label colour on every turn)."""
    def linear(c: float) -> float:
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (linear(c) for c in _rgb(colour))
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


register_cache(relative_luminance.cache_clear)


def contrast_ratio(a: str, b: str) -> float:
    """WCAG 2.1 contrast ratio of two colours, from 1 (equal) to 21 (black on white)."""
    la, lb = sorted((relative_luminance(a), relative_luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def label_colour(colour: str) -> str:
    """Black or white, whichever is more legible on ``colour``."""
    return BLACK if contrast_ratio(colour, BLACK) >= contrast_ratio(colour, WHITE) else WHITE


def check_colour(colour: object, where: str) -> str:
    """``colour`` as ``#rrggbb`` lower case, or a :class:`ScenarioError` naming ``where``."""
    if not isinstance(colour, str) or not _HEX.match(colour):
        raise ScenarioError(f"{where}: colour must be '#rrggbb' (hexadecimal), got {colour!r}")
    colour = "#" + "".join(d * 2 for d in colour[1:]) if len(colour) == 4 else colour
    colour = colour.lower()
    ratio = contrast_ratio(colour, label_colour(colour))
    if ratio < MIN_CONTRAST:  # pragma: no cover - impossible with black or white (see the module's note)
        raise ScenarioError(f"{where}: no legible label on colour {colour}: contrast {ratio:.2f}:1 < {MIN_CONTRAST}:1")
    return colour
