"""airr._config.unknown_key: the unknown-key text a manifest and a captures file share."""
from __future__ import annotations

from airr._config import unknown_key


def test_unknown_key_names_the_first_unknown_key_a_close_match_and_the_allowed_ones():
    allowed = ("images", "scene", "version")
    assert unknown_key({"scene": 1, "imagse": [], "zzz": 0}, allowed) == (
        "unknown key 'imagse' (did you mean 'images'?); allowed: images, scene, version")
    assert unknown_key({"qq": 1}, allowed, what="field") == "unknown field 'qq'; allowed: images, scene, version"
    assert unknown_key({"scene": 1, "version": 2}, allowed) is None
