"""Bounded least-recently-used caches: the renderer's edge textures, the fit's source texels,
ghosts and detached renders, the surface ghost's shares of Eq. 8, the MTF estimators' plans,
bases and scratch buffers, the reduced model's transfers.

Each holds arrays that are costly to build and reused across a fit's steps; a process that
fits many datasets (a coverage study, a notebook) must not keep them all. One policy for all
of them, :class:`LRUCache`: beyond its size a cache drops the entry used longest ago, so that
what a fit's stages keep asking for stays while a finished dataset's entries go. Pure builders
with hashable inputs use ``functools.lru_cache`` instead, registered the same way.
"""
from __future__ import annotations

import gc
import sys
from collections import OrderedDict
from typing import Any, Callable, Generic, Hashable, TypeVar

__all__ = ["LRUCache", "clear_caches", "register_cache"]

#: How each module-level cache of the package is emptied (:func:`register_cache`).
_CLEARERS: list[Callable[[], None]] = []


def register_cache(clear: Callable[[], None]) -> Callable[[], None]:
    """Records how a module-level cache is emptied (its ``clear`` or an ``lru_cache``'s
    ``cache_clear``), for :func:`clear_caches`; returns it."""
    _CLEARERS.append(clear)
    return clear


def clear_caches() -> None:
    """Empties every module-level cache of the package and hands the memory back.

    Each cache is bounded, but together they hold a few gigabytes after a process has
    rendered many different scenes (loaded Mitsuba scenes with their textures, edge sources,
    reduced-model grids, MTF plans): a notebook or a test session that moves on to other
    datasets calls this. Also frees Dr.Jit's pool of released device memory, if Dr.Jit is
    loaded. Nothing that is cached is needed for correctness; the next call rebuilds it.
    """
    for clear in _CLEARERS:
        clear()
    gc.collect()
    drjit = sys.modules.get("drjit")
    if drjit is not None and hasattr(drjit, "flush_malloc_cache"):
        drjit.flush_malloc_cache()

V = TypeVar("V")


class LRUCache(Generic[V]):
    """A mapping of at most ``size`` entries that drops the least recently used one.

    Args:
        size: the most entries kept (at least 1); with ``weight``, the most total weight.
        copy: applied to a value as it goes in and as it comes out (e.g. ``Tensor.clone``)
            where callers may change what they get; None: values are shared.
        weight: a value's weight (e.g. its bytes); None: every entry weighs 1. The newest
            entry is kept even when it alone weighs more than ``size``.
        register: empty it with :func:`clear_caches` (a module-level cache); False for a
            cache owned by an object, which goes with it.

    Raises:
        ValueError: ``size`` < 1.
    """

    def __init__(self, size: int, copy: Callable[[V], V] | None = None,
                 weight: Callable[[V], int] | None = None, register: bool = True) -> None:
        if int(size) < 1:
            raise ValueError(f"airr._cache.LRUCache(): size={size!r} must be >= 1.")
        self.size = int(size)
        self._copy = copy
        self._weight = weight
        self._total = 0
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        if register:
            register_cache(self.clear)

    def get(self, key: Hashable) -> V | None:
        """The value at ``key`` (a copy where the cache copies), now the most recent; None if absent."""
        if key not in self._items:
            return None
        self._items.move_to_end(key)
        value = self._items[key]
        return value if self._copy is None else self._copy(value)

    def put(self, key: Hashable, value: V) -> None:
        """Keeps ``value`` (a copy where the cache copies) at ``key`` as the most recent entry."""
        if key in self._items:
            self._total -= self._weigh(self._items.pop(key))
        kept = value if self._copy is None else self._copy(value)
        self._items[key] = kept
        self._total += self._weigh(kept)
        while len(self._items) > 1 and self._total > self.size:
            self._total -= self._weigh(self._items.popitem(last=False)[1])

    def _weigh(self, value: V) -> int:
        return 1 if self._weight is None else int(self._weight(value))

    @property
    def weight(self) -> int:
        """The entries' total weight (their count without ``weight``)."""
        return self._total

    def get_or_build(self, key: Hashable, build: Callable[[], V]) -> V:
        """The value at ``key``, built by ``build()`` and kept when absent."""
        hit = self.get(key)
        if hit is not None:
            return hit
        value = build()
        self.put(key, value)
        return value if self._copy is None else self._copy(value)

    def clear(self) -> None:
        self._items.clear()
        self._total = 0

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items
