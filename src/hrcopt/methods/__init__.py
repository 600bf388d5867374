"""Decision-making methods M, selectable by name (``get_method``)."""

from __future__ import annotations

from typing import Protocol

from hrcopt.core.profiles import UtilityProfile
from hrcopt.core.utility import Iteration
from hrcopt.errors import UnknownNameError
from hrcopt.methods.extensive import ExtensiveForm, GameTree
from hrcopt.methods.normal_form import NormalForm, NormalFormGame


class Method(Protocol):
    """A method models the iteration as a game the strategies can solve."""

    name: str

    def build(self, iteration: Iteration, utilities: UtilityProfile) -> GameTree | NormalFormGame: ...


METHODS: dict[str, type] = {"pief": ExtensiveForm, "normal-form": NormalForm}


def register_method(name: str, factory: type) -> None:
    """Make a method class available by ``name``."""
    METHODS[name] = factory


def get_method(name: str | Method) -> Method:
    if not isinstance(name, str):
        return name
    try:
        return METHODS[name]()
    except KeyError:
        raise UnknownNameError(f"unknown method {name!r}; expected one of {', '.join(sorted(METHODS))}") from None


__all__ = ["Method", "get_method", "register_method", "METHODS", "ExtensiveForm", "NormalForm", "GameTree", "NormalFormGame"]
