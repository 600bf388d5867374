"""Named things of one kind, with one rule for adding them: the registries of tasks, metric
sets, methods, strategies, metrics and reward rules are each a :class:`Registry`.

The rule: a new name is added; a name already taken is refused (one error naming the name and
the ones registered) unless ``replace=True``, which puts the new object in the old one's place
(registering the very object already held under that name changes nothing). A registry holds
the objects themselves, so whatever is keyed by an object it returned sees a replacement as a
different object, and :attr:`Registry.contents` (the names with their objects, one value)
changes with every registration. Looking up a missing name raises one error listing the names
known.

A built-in entry may be given as where it lives instead (``lazy``: name -> ``"module:attribute"``):
the registry lists it, knows it and refuses the name to another object like any other, and imports
its module the first time the object itself is asked for (a command that decides with one strategy
does not load the others).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, Generic, TypeVar

from hrcopt.core.memo import HashedKey
from hrcopt.errors import InvalidGameError, UnknownNameError

T = TypeVar("T")

__all__ = ["Registry"]


class _Where(str):
    """A lazy entry of a registry: ``"module:attribute"``, imported when first looked up."""


class Registry(Mapping[str, T], Generic[T]):
    """The objects of one ``kind`` ("task", "metric set"...) by name, in the order registered.

    ``expects`` is the type every object must have; without it, objects must be callable (the
    registries of factories: tasks, methods, strategies). ``entries`` are the built-in ones, then
    ``lazy`` the built-in ones named by where they live (``"module:attribute"``)."""

    def __init__(self, kind: str, expects: type | None = None, entries: Mapping[str, T] | Iterable[tuple[str, T]] = (),
                 lazy: Mapping[str, str] | None = None):
        self.kind = kind
        self.expects = expects
        self._entries: dict[str, Any] = {}
        self._contents: HashedKey | None = None
        for name, value in dict(entries).items():
            self.register(value, name)
        for name, where in dict(lazy or {}).items():
            module, sep, attribute = where.partition(":")
            if not sep or not module or not attribute or name in self._entries:
                raise InvalidGameError(f"a lazy {self.kind} {name!r} must be a new name at 'module:attribute', got {where!r}")
            self._entries[name] = _Where(where)

    def _check(self, value: Any) -> None:
        if self.expects is not None and not isinstance(value, self.expects):
            raise InvalidGameError(f"a {self.kind} must be a {self.expects.__name__}, got {type(value).__name__}")
        if self.expects is None and not callable(value):
            raise InvalidGameError(f"a {self.kind} factory must be callable, got {type(value).__name__}")

    def register(self, value: T, name: str | None = None, replace: bool = False) -> T:
        """Add ``value`` under ``name`` (by default its own ``name`` attribute) and return it."""
        self._check(value)
        if name is None:
            name = getattr(value, "name", None)
        if not isinstance(name, str) or not name:
            raise InvalidGameError(f"a {self.kind} name must be a non-empty string, got {name!r}")
        held = self[name] if name in self._entries else None
        if held is not None and held is not value and not replace:
            raise InvalidGameError(f"a {self.kind} named {name!r} is already registered (registered: "
                                   f"{', '.join(self._entries)}); pass replace=True to replace it")
        self._entries[name] = value
        self._contents = None
        return value

    def unregister(self, name: str) -> T:
        """Remove the object registered as ``name`` and return it."""
        value = self[name]
        del self._entries[name]
        self._contents = None
        return value

    def lazy(self) -> dict[str, str]:
        """The entries not imported yet: name -> ``"module:attribute"``."""
        return {name: str(value) for name, value in self._entries.items() if isinstance(value, _Where)}

    @property
    def contents(self) -> HashedKey:
        """The (name, object) pairs registered now, as one value hashed once: a cache whose key
        holds it never answers for an object that has been replaced or removed since (the
        objects compare as the objects do: a metric set or a factory by identity). The lazy
        entries are imported for it."""
        if self._contents is None:
            self._contents = HashedKey(tuple((name, self[name]) for name in list(self._entries)))
        return self._contents

    def __getitem__(self, name: str) -> T:
        try:
            value = self._entries[name]
        except (KeyError, TypeError):
            raise UnknownNameError(f"unknown {self.kind} {name!r}; expected one of {', '.join(sorted(self._entries))}") from None
        if isinstance(value, _Where):
            module, _, attribute = value.partition(":")
            value = getattr(importlib.import_module(module), attribute)
            self._check(value)
            self._entries[name] = value  # the same object as the lazy entry stood for: contents unchanged
        return value

    def __contains__(self, name: object) -> bool:
        try:
            return name in self._entries
        except TypeError:
            return False

    def get(self, name: str, default: Any = None) -> Any:
        return self[name] if name in self else default

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._entries)})"
