"""Derivative-free search for ``mtf=exact`` (the paper's MTF stays outside the graph).

The stages fit one or two log-parameters (log a, log c_mm) on common-random-number renders,
so the loss is a smooth deterministic function: Nelder-Mead in 2-D (stage 1), bounded Brent
in 1-D (stage 2) need no gradient and a few dozen evaluations.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np
from scipy.optimize import minimize, minimize_scalar

__all__ = ["bounded_scalar", "nelder_mead"]

#: Initial simplex / bracket half-width in log-parameter (about +-15 %).
INITIAL_STEP = 0.15


def nelder_mead(
    fun: Callable[[np.ndarray], float],
    x0: np.ndarray,
    bounds: tuple[np.ndarray, np.ndarray],
    search: Any,
) -> tuple[np.ndarray, float]:
    """Bounded Nelder-Mead from ``x0`` with an initial simplex of :data:`INITIAL_STEP`.

    Args:
        fun: loss of a ``(n,)`` point.
        x0: ``(n,)`` start, inside ``bounds``.
        bounds: ``(low, high)`` arrays of shape ``(n,)``.
        search: ``max_evals``, ``xatol``, ``fatol`` (:class:`airr.fit.config.SearchConfig`).

    Returns:
        ``(x, f(x))`` at the best point found.
    """
    x0 = np.asarray(x0, dtype=float)
    lo, hi = (np.asarray(b, dtype=float) for b in bounds)
    simplex = [x0]
    for i in range(x0.size):
        x = x0.copy()
        x[i] = x[i] + INITIAL_STEP if x[i] + INITIAL_STEP <= hi[i] else x[i] - INITIAL_STEP
        simplex.append(x)
    res = minimize(
        fun,
        x0,
        method="Nelder-Mead",
        bounds=list(zip(lo, hi)),
        options={
            "initial_simplex": np.array(simplex),
            "maxfev": int(search.max_evals),
            "xatol": float(search.xatol),
            "fatol": float(search.fatol),
        },
    )
    return np.asarray(res.x, dtype=float), float(res.fun)


def bounded_scalar(fun: Callable[[float], float], x0: float, bounds: tuple[float, float], search: Any) -> float:
    """Brent's bounded minimisation over ``x0 +- 2 INITIAL_STEP`` clipped to ``bounds``.

    Returns:
        The minimiser (log-parameter).
    """
    lo = max(bounds[0], x0 - 2 * INITIAL_STEP)
    hi = min(bounds[1], x0 + 2 * INITIAL_STEP)
    res = minimize_scalar(
        lambda x: fun(float(x)),
        bounds=(lo, hi),
        method="bounded",
        options={"maxiter": int(search.max_evals), "xatol": float(search.xatol)},
    )
    return float(res.x)
