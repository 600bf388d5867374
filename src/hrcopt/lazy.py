"""Names of a package imported from their modules when first asked for (a module-level
``__getattr__``, PEP 562): a package lists what it offers and where each name lives, and a
program that uses one of them loads that module only (``hrcopt --help`` loads no numpy, a
decision under ``spe`` no other strategy)."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(package: str, where: Mapping[str, str], namespace: dict[str, Any]) -> Callable[[str], Any]:
    """The ``__getattr__`` of ``package``: ``name`` imported from the module ``where[name]``
    (a full module name) the first time it is asked for, then kept in the package's
    ``namespace`` (its ``globals()``) so that later look-ups are plain attribute reads; any
    other name raises the AttributeError Python's own look-up would."""

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = namespace[name] = getattr(importlib.import_module(module), name)
        return value

    return __getattr__
