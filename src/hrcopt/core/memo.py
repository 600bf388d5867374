"""Caches that cannot go stale, by construction, and the one place that empties them all.

The paper's iteration is the same every turn (Sec. 5.1.2): a robot meets the same inputs again
and again, so the utilities f_u (Eq. 7), the game tree and its solution are computed once per
distinct input and looked up afterwards. Every cache of the library follows one rule: **it is
keyed by immutable values that the key itself holds**, never by an object's address (``id``)
nor by a name that can be registered again.

* A *value* (:func:`is_value`: hashable with a hash of its own type, e.g. a frozen dataclass,
  a tuple, a number or a string) keys by itself.
* Anything else (an object hashed by identity, or one that cannot be hashed, such as a frozen
  dataclass holding a dict) is *snapshotted* (:func:`snapshot`, a deep copy) when it enters an
  :class:`~hrcopt.core.Iteration`, a :class:`~hrcopt.core.utility.WeightedReward`,
  a :class:`~hrcopt.core.decision.DecisionFunction` or a robot: nobody else holds the copy, so
  changing the object given afterwards changes nothing that was computed from it, and the
  next object built from it gets its own answers. A snapshot that cannot be hashed keys as
  :class:`Held` (equal to an equal snapshot, by ``==``). Types that are immutable by
  construction (a :class:`~hrcopt.core.utility.MetricSet`) are their own snapshot.

:class:`BoundedCache` keeps at most ``size`` entries (the oldest are dropped first), so a
long-running service that meets ever new inputs holds a bounded amount of memory; it is safe to
use from several threads. Every BoundedCache, and every other cache registered with
:func:`register_cache`, is emptied by :func:`clear_caches`.
"""

from __future__ import annotations

import copy
import dataclasses
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable, Hashable, Mapping
from typing import Any

__all__ = ["BoundedCache", "HashedKey", "Held", "Immutable", "Singleton", "clear_caches", "is_value", "register_cache", "snapshot", "tuple_hash",
           "value_key"]

_CACHES: weakref.WeakSet = weakref.WeakSet()
_CLEARERS: list[Callable[[], None]] = []


class BoundedCache:
    """A dict of at most ``size`` entries, first in first out, or, with ``lru``, the least
    recently used dropped first (emptied by :func:`clear_caches`)."""

    __slots__ = ("_data", "_lock", "size", "lru", "__weakref__")

    def __init__(self, size: int, lru: bool = False) -> None:
        if size < 1:
            raise ValueError(f"a cache holds at least one entry, got size {size!r}")
        self.size = int(size)
        self.lru = bool(lru)
        self._data: OrderedDict[Hashable, Any] = OrderedDict()  # drops its oldest entry in O(1)
        self._lock = threading.Lock()
        _CACHES.add(self)

    def get(self, key: Hashable) -> Any:
        """The value stored for ``key``, None when there is none."""
        found = self._data.get(key)
        if found is not None and self.lru:
            with self._lock:
                if key in self._data:
                    self._data.move_to_end(key)
        return found

    def put(self, key: Hashable, value: Any) -> Any:
        """Store ``value`` for ``key`` (dropping the oldest entry when full); return ``value``."""
        with self._lock:
            data = self._data
            data[key] = value  # a key stored already keeps its place
            if len(data) > self.size:
                data.popitem(last=False)
        return value

    def clear(self) -> None:
        if self._data:
            with self._lock:
                self._data.clear()

    def __len__(self) -> int:
        return len(self._data)


def register_cache(clear: Callable[[], None]) -> Callable[[], None]:
    """Have :func:`clear_caches` call ``clear`` too (e.g. a ``functools.lru_cache``'s
    ``cache_clear``); returns it."""
    _CLEARERS.append(clear)
    return clear


def clear_caches() -> None:
    """Empty every cache of the library (each :class:`BoundedCache` and each one registered with
    :func:`register_cache`): what follows is computed from scratch. The caches are never
    needed for a right answer, only for speed."""
    for cache in list(_CACHES):
        cache.clear()
    for clear in _CLEARERS:
        clear()


# -- keys ----------------------------------------------------------------------------------------
def is_value(obj: object) -> bool:
    """Whether ``obj`` keys by itself: it can be hashed and its type defines its own hash (a
    frozen dataclass, a tuple, a number, a string; not an object hashed by its identity)."""
    if type(obj).__hash__ is object.__hash__:
        return False
    try:
        hash(obj)
    except TypeError:
        return False
    return True


class Immutable:
    """A type immutable by construction (it copies what it is given and offers no way to change
    it): a copy of it, deep or not, is itself, so :func:`snapshot` keeps the object."""

    __slots__ = ()

    def __copy__(self) -> Any:
        return self

    def __deepcopy__(self, memo: dict) -> Any:
        return self


class Singleton(Immutable):
    """A type without parameters (a method or a strategy of the library): all its instances are
    one object, so keying by the object (at the speed of an identity hash) is keying by its
    value. A type with parameters is a frozen dataclass instead (equal by its parameters)."""

    __slots__ = ()
    _instance: Any = None

    def __new__(cls, *args: Any, **kwargs: Any) -> Any:
        if args or kwargs:  # a subclass that takes parameters: an object of its own
            return super().__new__(cls)
        found = cls.__dict__.get("_instance")
        if found is None:
            found = super().__new__(cls)
            cls._instance = found
        return found


def snapshot(obj: Any) -> Any:
    """``obj`` itself when it is a value (:func:`is_value`), else a deep copy that only the
    caller holds (what it keys its caches with). A type immutable by construction makes
    ``copy.deepcopy`` return the object itself."""
    return obj if is_value(obj) else copy.deepcopy(obj)


class Held:
    """The key of a snapshot that cannot be hashed (it holds a dict, say): equal to another
    Held of the same type whose object is ``==`` to its own; the hash is computed once, from
    the object's contents. Only a snapshot may be held: an object that others can change
    would change the key."""

    __slots__ = ("value", "_hash")

    def __init__(self, value: Any) -> None:
        self.value = value
        self._hash = hash((type(value).__qualname__, _fingerprint(value, 0)))

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, Held) or self._hash != other._hash or type(self.value) is not type(other.value):
            return False
        if self.value is other.value:
            return True
        try:
            return (self.value == other.value) is True
        except Exception:  # noqa: BLE001 - a comparison that fails is no match
            return False

    def __repr__(self) -> str:
        return f"Held({self.value!r})"


def value_key(obj: Any) -> Hashable:
    """The cache key of ``obj``, which must be a value or a snapshot: itself when it can be
    hashed, else :class:`Held`."""
    try:
        hash(obj)
    except TypeError:
        return Held(obj)
    return obj


def _fingerprint(obj: Any, depth: int) -> int:
    """A hash of ``obj``'s contents, equal for equal contents (dicts, lists, sets, dataclass
    fields and instance attributes are read; below eight levels only the type counts)."""
    try:
        return hash(obj)
    except TypeError:
        pass
    if depth > 8:
        return hash(type(obj).__qualname__)
    d = depth + 1
    if isinstance(obj, Mapping):
        return hash(frozenset((_fingerprint(k, d), _fingerprint(v, d)) for k, v in obj.items()))
    if isinstance(obj, (list, tuple)):
        return hash(tuple(_fingerprint(v, d) for v in obj))
    if isinstance(obj, (set, frozenset)):
        return hash(frozenset(_fingerprint(v, d) for v in obj))
    if dataclasses.is_dataclass(obj):
        return hash(tuple(_fingerprint(getattr(obj, f.name), d) for f in dataclasses.fields(obj) if f.compare))
    attributes = getattr(obj, "__dict__", None)
    if attributes is not None:
        return hash((type(obj).__qualname__, _fingerprint(attributes, d)))
    return hash(type(obj).__qualname__)


class HashedKey:
    """A tuple whose hash is computed once (tuples recompute theirs, and an iteration's agents
    with their actions take microseconds to hash). Equal when the tuples are equal; the same
    object compares equal at once. Its elements must be values or snapshots; one that cannot
    be hashed contributes its type to the hash and still compares by ``==``."""

    __slots__ = ("key", "_hash")

    def __init__(self, key: tuple) -> None:
        self.key = key
        self._hash = tuple_hash(key)

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        return isinstance(other, HashedKey) and self._hash == other._hash and self.key == other.key

    def __repr__(self) -> str:
        return f"HashedKey({self.key!r})"


def tuple_hash(key: tuple) -> int:
    """hash(key), or, when an element cannot be hashed, a hash in which that element counts by
    its type (consistent with ``==``: equal tuples hash alike)."""
    try:
        return hash(key)
    except TypeError:
        return hash(tuple(_hash_or_type(x) for x in key))


def _hash_or_type(value: object) -> int:
    try:
        return hash(value)
    except TypeError:
        return hash(type(value).__qualname__)
