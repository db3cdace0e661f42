"""airr._cache.remember: built once per key, bounded, the oldest entry dropped first."""
from __future__ import annotations

from airr._cache import remember


def test_remember_builds_once_and_drops_the_oldest():
    cache: dict = {}
    built: list[str] = []

    def make(k: str):
        return lambda: built.append(k) or k.upper()

    assert remember(cache, "a", make("a"), 2) == "A"
    assert remember(cache, "a", make("a"), 2) == "A" and built == ["a"]  # cached, not rebuilt
    remember(cache, "b", make("b"), 2)
    remember(cache, "c", make("c"), 2)  # a third key: "a", the oldest, goes
    assert list(cache) == ["b", "c"] and built == ["a", "b", "c"]
    assert remember(cache, "a", make("a"), 2) == "A" and built[-1] == "a" and list(cache) == ["c", "a"]
