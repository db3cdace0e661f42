"""The Mitsuba module for the optics' Dr.Jit twins, in the variant :mod:`airr.render` chose.

The optics never choose a variant (that is :func:`airr.ensure_variant`'s job, in
:mod:`airr.render`): they use the one set. ``import airr`` arranges that the first
``import mitsuba`` of the process sets airr's variant (:mod:`airr`'s docstring), so a caller
that holds Mitsuba arrays has one.
"""
from __future__ import annotations

from typing import Any

#: The variants airr renders with (:func:`airr.ensure_variant`).
SUPPORTED_VARIANTS = ("llvm_ad_mono", "cuda_ad_mono")


def mitsuba_in_variant(api: str) -> tuple[Any, str]:
    """``(mitsuba, variant)`` with a variant airr supports already set.

    Raises:
        RuntimeError: naming ``api``, when no such variant is set (none, or e.g. ``scalar_rgb``).
    """
    import mitsuba as mi

    variant = mi.variant()
    if variant not in SUPPORTED_VARIANTS:
        raise RuntimeError(
            f"{api}: the Mitsuba variant is {variant!r}; allowed: {', '.join(SUPPORTED_VARIANTS)} "
            "(call airr.ensure_variant() or import airr.render first)."
        )
    return mi, variant
