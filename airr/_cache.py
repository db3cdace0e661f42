"""A small bounded cache: the renderer's edge textures, the fit's source texels and ghosts,
the surface ghost's shares of Eq. 8.

Each holds a few large arrays that are costly to build and reused across a fit's steps; a
process that fits many datasets (a coverage study, a notebook) must not keep them all.
"""
from __future__ import annotations

from typing import Any, Callable, Hashable

__all__ = ["remember"]


def remember(cache: dict, key: Hashable, build: Callable[[], Any], size: int) -> Any:
    """``cache[key]``, built by ``build()`` when missing; beyond ``size`` entries the oldest
    goes first (insertion order)."""
    value = cache.get(key)
    if value is None:
        value = build()
        while len(cache) >= max(int(size), 1):
            cache.pop(next(iter(cache)))
        cache[key] = value
    return value
