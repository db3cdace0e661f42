"""airr._cache: one least-recently-used policy for the package's caches."""
from __future__ import annotations

import pytest
import torch

from airr import _cache
from airr._cache import LRUCache


def test_the_least_recently_used_entry_goes_first():
    c = LRUCache(2)
    c.put("a", 1)
    c.put("b", 2)
    assert c.get("a") == 1  # "a" is now the most recent
    c.put("c", 3)
    assert "b" not in c and c.get("a") == 1 and c.get("c") == 3 and len(c) == 2


def test_get_or_build_builds_once():
    c = LRUCache(4)
    calls = []
    for _ in range(3):
        assert c.get_or_build("k", lambda: calls.append(1) or 7) == 7
    assert calls == [1]


def test_a_copying_cache_hands_out_copies_that_callers_may_change():
    c = LRUCache(2, copy=lambda t: t.detach().clone())
    t = torch.zeros(3)
    c.put("k", t)
    t.add_(1.0)  # the caller's tensor: the kept one is not changed
    got = c.get("k")
    got.add_(5.0)
    assert torch.equal(c.get("k"), torch.zeros(3))


def test_a_size_below_one_is_refused():
    with pytest.raises(ValueError, match=r"airr._cache.LRUCache\(\): size=0 must be >= 1"):
        LRUCache(0)


def test_a_weighed_cache_keeps_its_total_weight_and_the_newest_entry():
    c = LRUCache(10, weight=len, register=False)
    c.put("a", "xxxx")
    c.put("b", "yyyy")
    assert c.get("a") == "xxxx"  # "a" is now the most recent
    c.put("c", "zzzz")  # 12 > 10: "b" goes
    assert "b" not in c and c.weight == 8 and len(c) == 2
    c.put("a", "x")  # a replaced entry's old weight is taken off
    assert c.weight == 5
    c.put("big", "w" * 30)  # over the size alone: kept, everything older goes
    assert len(c) == 1 and "big" in c and c.weight == 30


def test_clear_caches_empties_module_caches_but_not_owned_ones():
    module_level, owned = LRUCache(4), LRUCache(4, register=False)
    module_level.put("k", 1)
    owned.put("k", 1)
    _cache.clear_caches()
    assert len(module_level) == 0 and len(owned) == 1
    _cache._CLEARERS.remove(module_level.clear)
