"""MTF estimators: exact ISO 12233 slanted edge and a differentiable torch surrogate."""
from __future__ import annotations

__all__: list[str] = []
