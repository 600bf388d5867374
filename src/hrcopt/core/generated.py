"""Python functions written for one shape, their loops unrolled (as :mod:`dataclasses` writes a
class's ``__init__``): a new decision on a small tree is a few arithmetic operations per leaf,
and the loops over its cells and nodes cost more than the arithmetic. Used for the compiled
Eq. 7 of a small subgame's leaves (:meth:`hrcopt.core.utility.UtilityFunction.compiled_rows`)
and its backward induction (:func:`hrcopt.strategies.nash.small_tree_solution`). Every number
of a generated function is written with :func:`repr` (a float's repr reads back to the same
float), so it computes what the loop it replaces computes, in the same order of operations."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def function(name: str, lines: list[str], namespace: dict[str, Any]) -> Callable[..., Any]:
    """The function ``name`` defined by the source ``lines`` (a ``def`` and its body), whose
    global names are ``namespace``'s; its source is kept as ``__source__``."""
    source = "\n".join(lines) + "\n"
    scope = dict(namespace)
    exec(compile(source, f"<hrcopt.generated {name}>", "exec"), scope)  # noqa: S102 - source written here from numbers and names
    made = scope[name]
    made.__source__ = source
    return made
