"""Shared test fixtures (test helpers live in one place: tests/helpers.py and here)."""
from __future__ import annotations

import pathlib

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def repo_root() -> pathlib.Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def mi_variant() -> str:
    """Sets the renderer's variant once for the whole session and returns its name."""
    from airr.render.variant import ensure_variant

    return ensure_variant()
