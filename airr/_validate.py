"""The one check of a plain number at the package's public edges.

Every public function and settings object that takes a count, a distance, a fraction or a
seed asks :func:`number` instead of repeating ``isinstance(v, bool) or not isinstance(...)``.
One owner keeps the rules the same everywhere:

* a number is a real number that is not a bool: ``int``, ``float``, a NumPy integer or
  floating scalar (``numbers.Real``); ``True`` is refused although Python counts it as 1;
* ``integer=True`` asks for an integral type (``int``, a NumPy integer); ``3.0`` is refused;
* NaN and infinities are refused; so are strings, ``None`` (unless ``allow_none``), tensors
  and arrays (callers that take a one-element tensor take its value out first);
* the message is ``"{name}={value!r} must be {allowed}"``, ``allowed`` made from the bounds
  (``"an integer >= 1"``, ``"a finite number > 0 and <= 1 (mm)"``); the caller puts its API
  name in ``name`` (``"airr.render_midair(): spp"``) or in the ``error`` it passes, so every
  message starts with the API, quotes the bad value and says what is allowed.

Nothing here imports the rest of the package, so any module can use it.
"""
from __future__ import annotations

import math
import numbers
from typing import Any, Callable

__all__ = ["allowed_text", "is_number", "number"]


def is_number(value: Any, *, integer: bool = False) -> bool:
    """Whether ``value`` has a number's type (module docstring); NaN and inf count as numbers.

    Args:
        value: anything.
        integer: ask for an integral type (``int``, a NumPy integer).

    Returns:
        True for a real number, not a bool (an integral one with ``integer``).
    """
    kind = numbers.Integral if integer else numbers.Real
    return isinstance(value, kind) and not isinstance(value, bool)


def _bound(b: float) -> str:
    """A bound as written in messages: ``40`` for 40.0, the full repr where ``:g`` would round."""
    if isinstance(b, numbers.Integral) or (float(b).is_integer() and abs(b) < 1e16):
        return str(int(b))
    short = f"{b:g}"
    return short if float(short) == b else repr(float(b))


def allowed_text(
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    integer: bool = False,
    allow_none: bool = False,
    unit: str = "",
) -> str:
    """What :func:`number` says is allowed for these settings, e.g. ``"an integer >= 1"``.

    An integer with only ``ge`` and ``le`` reads ``"an integer from 1 to 5"``; ``unit`` goes in
    brackets at the end (``"a finite number > 0 (mm)"``).
    """
    if integer and ge is not None and le is not None and gt is None and lt is None:
        text = f"an integer from {_bound(ge)} to {_bound(le)}"
    else:
        limits = [f"{op} {_bound(b)}" for op, b in ((">", gt), (">=", ge), ("<", lt), ("<=", le)) if b is not None]
        text = " ".join(["an integer" if integer else "a finite number", " and ".join(limits)]).strip()
    if unit:
        text += f" ({unit})"
    return f"None or {text}" if allow_none else text


def _within(x: Any, gt: Any, ge: Any, lt: Any, le: Any) -> bool:
    return (
        (gt is None or x > gt)
        and (ge is None or x >= ge)
        and (lt is None or x < lt)
        and (le is None or x <= le)
    )


def number(
    name: str,
    value: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    integer: bool = False,
    allow_none: bool = False,
    unit: str = "",
    error: Callable[[str], Exception] = ValueError,
) -> float | int | None:
    """Checks a plain number against the module docstring's rules and the given bounds.

    Args:
        name: what the message calls the value, with the caller's API in front where the
            ``error`` does not add it: ``"airr.scene.SceneConfig: image_size_mm"``.
        value: the value to check.
        gt, ge, lt, le: bounds (``value > gt``, ``>= ge``, ``< lt``, ``<= le``); None: none.
        integer: ask for an integral type (``int``, a NumPy integer); bools never pass.
        allow_none: let ``None`` through (returned as None).
        unit: a unit or remark for the message, in brackets after the range (``"mm"``).
        error: makes the exception from the message; an exception class (ValueError,
            TypeError, a package error) or a function that adds a file and location.

    Returns:
        ``float(value)``, or ``int(value)`` with ``integer``; None for an allowed None.

    Raises:
        The ``error`` of ``"{name}={value!r} must be {allowed}"`` for a bool, a non-number,
        NaN, an infinity or a value outside the bounds (``allowed``: :func:`allowed_text`).
    """
    if value is None and allow_none:
        return None
    ok = is_number(value, integer=integer)
    if ok and integer:
        ok = _within(value, gt, ge, lt, le)  # exact comparisons: no float rounding of big ints
    elif ok:
        try:
            x = float(value)
        except OverflowError:  # an int too large for a float is not a finite float
            ok = False
        else:
            ok = math.isfinite(x) and _within(x, gt, ge, lt, le)
    if not ok:
        allowed = allowed_text(gt=gt, ge=ge, lt=lt, le=le, integer=integer, allow_none=allow_none, unit=unit)
        raise error(f"{name}={value!r} must be {allowed}")
    return int(value) if integer else float(value)
