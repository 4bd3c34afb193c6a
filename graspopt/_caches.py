"""Every cache graspopt keeps, in one place: bounded, thread-safe, and cleared by :func:`clear_caches`.

Two kinds:

* **shared** caches hold immutable values (program structures, row splits, cone templates) that any
  thread may reuse; lookups and inserts take a lock, values are built outside it;
* **per-thread** caches hold live solver objects (Clarabel, QOCO, SCS, HiGHS), which are updated in
  place before each solve and so must never be used by two threads at once: each thread gets its own
  bounded map, so a thread pool gives bit-for-bit the answers of serial calls.

:func:`cache_info` lists every cache with its size and bound.
"""

from __future__ import annotations

import functools
import threading
from collections import OrderedDict
from typing import Any, Callable, Generic, Hashable, TypeVar

V = TypeVar("V")

_REGISTRY: "dict[str, BoundedCache[Any] | Callable[..., Any]]" = {}
_REGISTRY_LOCK = threading.Lock()


class BoundedCache(Generic[V]):
    """A least-recently-used map with at most ``maxsize`` entries.

    Parameters
    ----------
    name : str
        Unique name, shown by :func:`cache_info`.
    maxsize : int
        Bound on the number of entries (per thread when ``per_thread``).
    per_thread : bool
        One map per thread (for mutable objects such as solvers).
    """

    __slots__ = ("name", "maxsize", "per_thread", "_data", "_lock", "_local", "_generation")

    def __init__(self, name: str, maxsize: int, *, per_thread: bool = False) -> None:
        if maxsize < 1:
            raise ValueError(f"maxsize: must be >= 1, got {maxsize}")
        self.name = name
        self.maxsize = int(maxsize)
        self.per_thread = per_thread
        self._data: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()
        self._local = threading.local()
        self._generation = 0
        _register(name, self)

    def _map(self) -> OrderedDict[Hashable, V]:
        if not self.per_thread:
            return self._data
        loc = self._local
        d = getattr(loc, "data", None)
        if d is None or loc.generation != self._generation:
            d = loc.data = OrderedDict()
            loc.generation = self._generation
        return d

    def get(self, key: Hashable, default: Any = None) -> Any:
        """The value stored under ``key`` (marked as recently used), else ``default``."""
        if self.per_thread:
            d = self._map()
            v = d.get(key, _MISSING)
            if v is _MISSING:
                return default
            d.move_to_end(key)
            return v
        with self._lock:
            v = self._data.get(key, _MISSING)
            if v is _MISSING:
                return default
            self._data.move_to_end(key)
            return v

    def put(self, key: Hashable, value: V) -> V:
        """Store ``value`` (evicting the least recently used entry when full) and return it.

        For a shared cache where another thread stored ``key`` first, the stored value is kept and
        returned, so that every thread uses the same object.
        """
        if self.per_thread:
            d = self._map()
            d[key] = value
            d.move_to_end(key)
            while len(d) > self.maxsize:
                d.popitem(last=False)
            return value
        with self._lock:
            old: V = self._data.get(key, _MISSING)
            if old is not _MISSING:
                self._data.move_to_end(key)
                return old
            self._data[key] = value
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)
            return value

    def get_or_build(self, key: Hashable, build: Callable[[], V]) -> V:
        """``get(key)``, or ``put(key, build())`` when absent (``build`` runs outside the lock)."""
        v: V = self.get(key, _MISSING)
        if v is _MISSING:
            v = self.put(key, build())
        return v

    def pop(self, key: Hashable) -> None:
        """Forget ``key`` (in this thread's map for a per-thread cache)."""
        if self.per_thread:
            self._map().pop(key, None)
            return
        with self._lock:
            self._data.pop(key, None)

    def clear(self) -> None:
        """Empty the cache (every thread's map for a per-thread cache)."""
        with self._lock:
            self._data.clear()
            self._generation += 1

    def __len__(self) -> int:
        return len(self._map()) if self.per_thread else len(self._data)

    def __repr__(self) -> str:
        kind = "per-thread" if self.per_thread else "shared"
        return f"BoundedCache({self.name!r}, {kind}, {len(self)}/{self.maxsize})"


_MISSING: Any = object()


def _register(name: str, cache: "BoundedCache[Any] | Callable[..., Any]") -> None:
    with _REGISTRY_LOCK:  # a reloaded module replaces its own entry
        _REGISTRY[name] = cache


def lru(name: str, maxsize: int) -> Callable[[Callable[..., V]], Callable[..., V]]:
    """``functools.lru_cache(maxsize)`` for pure functions of hashable arguments, registered by name."""
    def wrap(fn: Callable[..., V]) -> Callable[..., V]:
        cached = functools.lru_cache(maxsize=maxsize)(fn)
        _register(name, cached)
        return cached
    return wrap


def clear_caches() -> None:
    """Empty every cache graspopt keeps (program structures, templates, solver objects).

    Results never depend on the caches; clearing frees memory and makes the next call of each
    kind rebuild its structures.  Objects cached on a :class:`~graspopt.Grasp` (its layouts) live
    as long as the grasp.
    """
    with _REGISTRY_LOCK:
        caches = list(_REGISTRY.values())
    for c in caches:
        if isinstance(c, BoundedCache):
            c.clear()
        else:
            c.cache_clear()  # type: ignore[attr-defined]


def cache_info() -> dict[str, tuple[int, int]]:
    """``{name: (entries, bound)}`` for every cache (per-thread caches: this thread's map)."""
    with _REGISTRY_LOCK:
        items = list(_REGISTRY.items())
    out: dict[str, tuple[int, int]] = {}
    for name, c in items:
        if isinstance(c, BoundedCache):
            out[name] = (len(c), c.maxsize)
        else:
            info = c.cache_info()  # type: ignore[attr-defined]
            out[name] = (int(info.currsize), int(info.maxsize or 0))
    return out
