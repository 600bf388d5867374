"""Decision-making methods M (Eq. 6), selectable by name (``get_method``): the perfect-information
extensive form ``pief`` (Sec. 4.1), the ``normal-form`` (Sec. 2.1) and the Bellman method
``bellman`` over the whole task (Eq. 8). Each follows :class:`hrcopt.core.decision.Method`. The
registry names each built-in method by where it lives; its module is imported when the method is
first looked up (or one of the names below first asked for): a decision by ``pief`` does not load
the Bellman method."""

from __future__ import annotations

from typing import TYPE_CHECKING

from hrcopt.core.decision import Method
from hrcopt.core.registry import Registry
from hrcopt.lazy import lazy_attributes

METHODS: Registry[type] = Registry("method", lazy={
    "pief": "hrcopt.methods.extensive:ExtensiveForm",
    "normal-form": "hrcopt.methods.normal_form:NormalForm",
    "bellman": "hrcopt.methods.bellman:BellmanMethod",
})

#: The names this package offers besides the registry's: each built-in method's class and the
#: games they build, from their modules.
_LAZY = {where.partition(":")[2]: where.partition(":")[0] for where in METHODS.lazy().values()}
_LAZY.update(GameTree="hrcopt.methods.extensive", NormalFormGame="hrcopt.methods.normal_form")

if TYPE_CHECKING:  # pragma: no cover
    from hrcopt.methods.bellman import BellmanMethod
    from hrcopt.methods.extensive import ExtensiveForm, GameTree
    from hrcopt.methods.normal_form import NormalForm, NormalFormGame


__getattr__ = lazy_attributes(__name__, _LAZY, globals())


def register_method(name: str, factory: type, replace: bool = False) -> None:
    """Make a method class available by ``name`` (in scenario files and on the command line)."""
    METHODS.register(factory, name, replace)


def get_method(name: str | Method) -> Method:
    if not isinstance(name, str):
        return name
    return METHODS[name]()


__all__ = ["Method", "get_method", "register_method", "METHODS", "BellmanMethod", "ExtensiveForm", "NormalForm", "GameTree",
           "NormalFormGame"]
