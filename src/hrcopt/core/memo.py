"""Bounded caches for values that are pure functions of immutable, hashable inputs (an
:class:`~hrcopt.core.utility.Iteration` and a metric set, a tree and the actions given).

The paper's iteration is the same every turn (Sec. 5.1.2): a robot meets the same inputs again
and again, so the utilities f_u (Eq. 7), the game tree and its solution are computed once per
distinct input and looked up afterwards. :class:`BoundedCache` keeps at most ``size`` entries
(the oldest are dropped first), so a long-running service that meets ever new inputs holds a
bounded amount of memory; it is safe to use from several threads.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable
from typing import Any

__all__ = ["BoundedCache", "HashedKey", "tuple_hash"]


class BoundedCache:
    """A dict of at most ``size`` entries, first in first out."""

    __slots__ = ("_data", "_lock", "size")

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ValueError(f"a cache holds at least one entry, got size {size!r}")
        self.size = int(size)
        self._data: OrderedDict[Hashable, Any] = OrderedDict()  # drops its oldest entry in O(1)
        self._lock = threading.Lock()

    def get(self, key: Hashable) -> Any:
        """The value stored for ``key``, None when there is none."""
        return self._data.get(key)

    def put(self, key: Hashable, value: Any) -> Any:
        """Store ``value`` for ``key`` (dropping the oldest entry when full); return ``value``."""
        with self._lock:
            data = self._data
            if key not in data and len(data) >= self.size:
                data.popitem(last=False)
            data[key] = value
        return value

    def clear(self) -> None:
        with self._lock:
            self._data.clear()

    def __len__(self) -> int:
        return len(self._data)


class HashedKey:
    """A tuple whose hash is computed once (tuples recompute theirs, and an iteration's agents
    with their actions take microseconds to hash). Equal when the tuples are equal; the same
    object compares equal at once. An element that cannot be hashed (a user's constraint
    holding a dict, say) contributes its type to the hash and still compares by ``==``."""

    __slots__ = ("key", "_hash", "names")

    def __init__(self, key: tuple) -> None:
        self.key = key
        self._hash = tuple_hash(key)
        self.names: tuple = ()  # what the holder wants to keep beside the key (an iteration: its agents' names)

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
