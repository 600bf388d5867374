"""Decision-making methods M (Eq. 6), selectable by name (``get_method``): the perfect-information
extensive form ``pief`` (Sec. 4.1), the ``normal-form`` (Sec. 2.1) and the Bellman method
``bellman`` over the whole task (Eq. 8). Each follows :class:`hrcopt.core.decision.Method`."""

from __future__ import annotations

from hrcopt.core.decision import Method
from hrcopt.core.registry import Registry
from hrcopt.methods.bellman import BellmanMethod
from hrcopt.methods.extensive import ExtensiveForm, GameTree
from hrcopt.methods.normal_form import NormalForm, NormalFormGame

METHODS: Registry[type] = Registry("method", entries={"pief": ExtensiveForm, "normal-form": NormalForm, "bellman": BellmanMethod})


def register_method(name: str, factory: type, replace: bool = False) -> None:
    """Make a method class available by ``name`` (in scenario files and on the command line)."""
    METHODS.register(factory, name, replace)


def get_method(name: str | Method) -> Method:
    if not isinstance(name, str):
        return name
    return METHODS[name]()


__all__ = ["Method", "get_method", "register_method", "METHODS", "BellmanMethod", "ExtensiveForm", "NormalForm", "GameTree",
           "NormalFormGame"]
