"""The stages' optimisers on log-parameters: Levenberg-Marquardt with a secant metric, torch
optimisers, and the derivative-free search of ``mtf=exact``.

* :func:`gauss_newton` with its :class:`GaussNewton` settings (``optim=gauss_newton``, the
  default): gradient steps preconditioned by J^T J, J from common-random-number differences
  followed by Broyden's update (:func:`broyden_update`) or by forward-mode autograd
  (:func:`forward_jacobian`).
* ``optim=adam|lbfgs|sgd``: torch optimisers on the reverse-mode gradient.
* ``mtf=exact``: Nelder-Mead / Brent (:mod:`airr.fit.search`) on the detached loss.

:func:`minimise` runs one round of any of them over ``x`` within bounds; the stages
(:mod:`airr.fit.stages`) call it. Nothing here knows about renders: a residual function
``x -> r(x)`` is all it sees.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import torch
import torch.autograd.forward_ad as fa
from hydra.utils import instantiate

from airr.fit.config import SearchConfig
from airr.fit.data import FitDataError
from airr.fit.search import bounded_scalar, nelder_mead

__all__ = [
    "GaussNewton",
    "Progress",
    "ResidualFn",
    "SolverSettings",
    "bounds_log",
    "broyden_update",
    "forward_jacobian",
    "gauss_newton",
    "minimise",
]

#: ``progress(evaluation, loss)``: called after every loss evaluation of a stage.
Progress = Callable[[int, float], None]
ResidualFn = Callable[[torch.Tensor], torch.Tensor]


@dataclass
class SolverSettings:
    """How the stages minimise: the optimiser node, the exact path's search, the rounds.

    Attributes:
        optim: the ``optim`` config node (a ``_target_`` mapping with ``_partial_: true``).
        search: :class:`airr.fit.config.SearchConfig` of ``mtf=exact``.
        exact: True for ``mtf=exact`` (derivative-free search instead of ``optim``).
        correction_rounds: the most rounds after the first, each after a new control-variate
            correction (``render.correction_rounds``).
        correction_tol: the rounds stop once one moves the estimate by at most this much in
            every log-parameter from where its correction was made (``render.correction_tol``).
    """

    optim: Any
    search: SearchConfig = field(default_factory=SearchConfig)
    exact: bool = False
    correction_rounds: int = 6
    correction_tol: float = 0.003


@dataclass(frozen=True)
class GaussNewton:
    """Settings of the Gauss-Newton-preconditioned gradient steps (``optim=gauss_newton``,
    the default) that :func:`gauss_newton` takes for the stages' small least-squares losses.

    The losses are sums of squared residuals r(x) (Eq. 6: the MTF differences; Eq. 7: the
    slope difference) over one or two log-parameters x. Each step takes the loss gradient
    g = 2 J^T r by autograd through render and surrogate MTF (end to end) and moves by
    ``-lr (2 J^T J)^-1 g``, at most ``max_step`` per coordinate. The metric J^T J comes from
    common-random-number forward differences of r (step ``fd_step``) once per round; with
    ``secant`` it follows the iterate by Broyden's rank-one update from every trial step of
    at least ``fd_step / 2`` (the residuals are evaluated there anyway: no extra render), so
    it stays right along the curved a-c valley. It only preconditions, the descent
    direction is the gradient's. ``gradient`` chooses:
    ``"autograd"`` (that reverse-mode gradient), ``"differences"`` (g = 2 J^T r with the
    difference Jacobian, no backward pass) or ``"jvp"`` (Gauss-Newton proper: J by
    forward-mode autograd, :func:`forward_jacobian`, recomputed at every accepted step).
    Not a ``torch.optim.Optimizer``: the loop needs the residuals, not a loss closure.

    Attributes:
        lr: step scale (1: the full Gauss-Newton step).
        max_step: largest change of any log-parameter per step.
        fd_step: forward-difference step of the metric (log-parameter).
        xtol: stop when every coordinate moves less than this.
        damping: initial Levenberg-Marquardt damping (relative to diag J^T J).
        gradient: ``"autograd"``, ``"differences"`` or ``"jvp"``.
        secant: Broyden updates of the metric between difference Jacobians (not with "jvp").

    Raises:
        ValueError: an unknown ``gradient``.
    """

    lr: float = 1.0
    max_step: float = 0.3
    fd_step: float = 0.02
    xtol: float = 1e-3
    damping: float = 1e-3
    gradient: str = "autograd"
    secant: bool = True

    def __post_init__(self) -> None:
        if self.gradient not in GRADIENTS:
            raise ValueError(
                f"airr.fit.GaussNewton: gradient={self.gradient!r}; allowed: 'jvp', 'autograd', 'differences'."
            )


#: :attr:`GaussNewton.gradient`'s choices.
GRADIENTS = ("autograd", "jvp", "differences")


def _gauss_newton_settings(optim: Any, lr: float | None) -> GaussNewton | None:
    """The :class:`GaussNewton` settings of an ``optim`` node (a partial of it), or None for a
    torch optimiser."""
    factory = instantiate(optim)
    if getattr(factory, "func", None) is not GaussNewton:
        return None
    return factory() if lr is None else factory(lr=float(lr))


def _optimizer(optim: Any, params: list[torch.Tensor], lr: float | None, iterations: int) -> torch.optim.Optimizer:
    factory = instantiate(optim)
    opt = factory(params) if lr is None else factory(params, lr=float(lr))
    if isinstance(opt, torch.optim.LBFGS):
        for g in opt.param_groups:
            g["max_iter"] = int(iterations)
            g["max_eval"] = int(iterations * 5 // 4) + 1
    return opt


def _schedule(lr: float, it: int, total: int) -> float:
    """Cosine decay from ``lr`` to ``lr / 20`` (settles a first-order iterate on the smooth CRN loss)."""
    frac = it / max(total - 1, 1)
    return lr * (0.05 + 0.95 * 0.5 * (1.0 + math.cos(math.pi * frac)))


def bounds_log(bounds: Any, name: str) -> tuple[float, float]:
    """``(log lo, log hi)`` of a ``[lo, hi]`` config pair, or a FitDataError naming ``name``."""
    lo, hi = float(bounds[0]), float(bounds[1])
    if not (0 < lo < hi):
        raise FitDataError(f"airr-fit: {name}={[lo, hi]!r} must be two increasing positive numbers.")
    return math.log(lo), math.log(hi)


def minimise(
    solver: SolverSettings,
    residual_fn: ResidualFn,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int,
    lr: float | None,
    history: list[float],
    progress: Progress | None,
) -> np.ndarray:
    """One optimisation round over log-parameters ``x`` within ``[lo, hi]``.

    Surrogate: the ``optim`` optimiser on ``x`` with gradients of ``loss_fn`` through the
    render (LBFGS: one ``step`` of up to ``iterations`` iterations with its line search;
    others: ``iterations`` steps, cosine-decayed learning rate), projected on the bounds.
    Exact: Nelder-Mead (2-D) or Brent (1-D) on the detached loss (:mod:`airr.fit.search`).
    The loss is ``sum(residual_fn(x)^2)``.
    """
    lo_t, hi_t = torch.from_numpy(lo), torch.from_numpy(hi)

    def loss_fn(x: torch.Tensor) -> torch.Tensor:
        r = residual_fn(x)
        return (r * r).sum()

    def record(loss: float) -> None:
        history.append(loss)
        if progress:
            progress(len(history), loss)

    if solver.exact:

        def f(x: np.ndarray) -> float:
            with torch.no_grad():
                loss = float(loss_fn(torch.as_tensor(np.atleast_1d(x), dtype=torch.float64)))
            record(loss)
            return loss

        if x0.size == 1:
            return np.array([bounded_scalar(lambda t: f(np.array([t])), float(x0[0]), (lo[0], hi[0]), solver.search)])
        return nelder_mead(f, x0, (lo, hi), solver.search)[0]

    settings = _gauss_newton_settings(solver.optim, lr)
    if settings is not None:
        return gauss_newton(residual_fn, np.clip(x0, lo, hi), lo, hi, iterations, record, settings)
    theta = torch.from_numpy(np.clip(x0, lo, hi)).clone().requires_grad_(True)
    opt = _optimizer(solver.optim, [theta], lr, iterations)
    if isinstance(opt, torch.optim.LBFGS):

        def closure() -> torch.Tensor:
            opt.zero_grad()
            loss = loss_fn(torch.maximum(torch.minimum(theta, hi_t), lo_t))
            loss.backward()
            record(float(loss))
            return loss

        opt.step(closure)
    else:
        base = [g["lr"] for g in opt.param_groups]
        for it in range(int(iterations)):
            for g, lr0 in zip(opt.param_groups, base):
                g["lr"] = _schedule(lr0, it, int(iterations))
            opt.zero_grad()
            loss = loss_fn(theta)
            loss.backward()
            opt.step()
            with torch.no_grad():
                theta.copy_(torch.maximum(torch.minimum(theta, hi_t), lo_t))
            record(float(loss))
    with torch.no_grad():
        return torch.maximum(torch.minimum(theta, hi_t), lo_t).numpy().copy()


def forward_jacobian(residual_fn: ResidualFn, x: np.ndarray) -> torch.Tensor:
    """``(M, n)`` Jacobian of ``residual_fn`` at ``x`` by forward-mode autograd, end to end.

    One forward-mode pass per parameter (a dual number through render, Dr.Jit's forward
    derivative and the surrogate MTF). The input also requires grad: ``dr.wrap`` only
    attaches Dr.Jit's AD to torch inputs that do.
    """
    cols = []
    with torch.enable_grad(), fa.dual_level():
        for i in range(x.size):
            tangent = torch.zeros(x.size, dtype=torch.float64)
            tangent[i] = 1.0
            primal = torch.from_numpy(x.copy()).requires_grad_(True)
            r = residual_fn(fa.make_dual(primal, tangent))
            cols.append(fa.unpack_dual(r).tangent.detach().double())
    return torch.stack(cols, dim=1)


def broyden_update(jac: torch.Tensor, dx: np.ndarray, dr: torch.Tensor) -> torch.Tensor:
    """Broyden's rank-one update of ``jac`` ``(M, n)``: the least change with ``J dx = dr``."""
    d = torch.from_numpy(np.asarray(dx, dtype=np.float64))
    return jac + torch.outer(dr - jac @ d, d) / float(d @ d)


def gauss_newton(
    residual_fn: ResidualFn,
    x0: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    iterations: int,
    record: Callable[[float], None],
    settings: GaussNewton = GaussNewton(),
) -> np.ndarray:
    """Levenberg-Marquardt on the gradient (:class:`GaussNewton` says how), from ``x0``.

    Args:
        residual_fn: ``x -> r(x)``, ``(n,)`` float64 tensor to ``(M,)`` residuals
            (differentiable in x for ``gradient="autograd"`` and ``"jvp"``).
        x0: ``(n,)`` the start, within ``[lo, hi]``.
        lo, hi: ``(n,)`` the bounds (steps are projected on them).
        iterations: the most loss evaluations of the round.
        record: called with every evaluated loss ``sum r^2``.
        settings: the step's settings.

    Returns:
        ``(n,)`` the best point found.
    """
    hp = dataclasses.asdict(settings)
    x = np.array(x0, dtype=np.float64)
    mode = str(hp["gradient"])
    fd_step = float(hp["fd_step"])

    def jacobian(x: np.ndarray) -> torch.Tensor:
        if mode == "jvp":
            return forward_jacobian(residual_fn, x)
        with torch.no_grad():
            r0 = residual_fn(torch.from_numpy(x)).double()
            cols = []
            for i in range(x.size):
                h = fd_step if x[i] + fd_step <= hi[i] else -fd_step
                xh = x.copy()
                xh[i] += h
                cols.append((residual_fn(torch.from_numpy(xh)).double() - r0) / h)
        return torch.stack(cols, dim=1)  # (M, n)

    def evaluate(x: np.ndarray, jac: torch.Tensor) -> tuple[float, torch.Tensor, torch.Tensor]:
        if mode == "autograd":
            t = torch.from_numpy(x).clone().requires_grad_(True)
            r = residual_fn(t)
            loss = (r * r).sum()
            (g,) = torch.autograd.grad(loss, t)
        else:
            with torch.no_grad():
                r = residual_fn(torch.from_numpy(x)).double()
            loss = (r * r).sum()
            g = 2.0 * jac.T @ r
        loss = float(loss.detach())
        record(loss)
        return loss, g.double(), r.detach().double()

    jac = jacobian(x)
    loss, g, r = evaluate(x, jac)
    damping = float(hp["damping"])
    secant = bool(hp["secant"]) and mode != "jvp"
    min_secant = 0.5 * fd_step
    for _ in range(int(iterations) - 1):
        # Levenberg-Marquardt: (J^T J + damping diag) dx = -g / 2, trust-limited.
        jtj = jac.T @ jac
        diag = torch.diag(torch.diag(jtj)) + 1e-15 * torch.eye(x.size, dtype=torch.float64)
        step = -float(hp["lr"]) * torch.linalg.solve(2.0 * (jtj + damping * diag), g).numpy()
        step = np.clip(step, -float(hp["max_step"]), float(hp["max_step"]))
        new = np.clip(x + step, lo, hi)
        moved = float(np.abs(new - x).max())
        if moved < float(hp["xtol"]):
            break
        new_loss, new_g, new_r = evaluate(new, jac)
        if secant and moved >= min_secant:
            # A secant over at least half the difference step: the Monte Carlo roughness of
            # the CRN residuals (a ~3 % scale in a) stays out of the metric.
            jac = broyden_update(jac, new - x, new_r - r)
        if new_loss < loss:
            x, loss, g, r = new, new_loss, new_g, new_r
            damping = max(damping / 3.0, 1e-6)
            if mode == "jvp":
                # Gauss-Newton proper: the exact Jacobian at every accepted point
                jac = jacobian(x)
                g = 2.0 * jac.T @ new_r
        else:
            damping *= 10.0
        if secant and mode == "differences":
            g = 2.0 * jac.T @ r  # the updated metric's model gradient at the current point
    return x

