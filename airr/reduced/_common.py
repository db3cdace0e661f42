"""Shared helpers of the reduced model: argument checks, dtype/device choice, interpolation.

Nothing here is public; the public functions in :mod:`airr.reduced.otf` and
:mod:`airr.reduced.analytic` validate their arguments with these helpers so that every error
starts with the public API's name, quotes the bad value and says what is allowed.
"""
from __future__ import annotations

import math
from typing import Any

import torch

from airr.scene import SceneConfig

def scalar_value(api: str, name: str, value: Any) -> float:
    """The float value of a scalar parameter (a number or a one-element tensor)."""
    if isinstance(value, torch.Tensor):
        if value.numel() != 1:
            raise ValueError(
                f"{api}: {name} must be a scalar (a number or a one-element tensor); "
                f"got a tensor of shape {tuple(value.shape)}."
            )
        return float(value.detach().reshape(()).cpu())
    if isinstance(value, bool):
        raise ValueError(f"{api}: {name}={value!r} must be a number, not a bool.")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{api}: {name}={value!r} must be a number.") from None


def check_positive(api: str, name: str, value: Any) -> float:
    """Refuses NaN, infinite and non-positive values; returns the float value."""
    x = scalar_value(api, name, value)
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{api}: {name}={x!r} out of range; allowed: a finite number > 0.")
    return x


def check_unit_interval(api: str, name: str, value: Any) -> float:
    """Refuses values outside [0, 1] (and NaN); returns the float value."""
    x = scalar_value(api, name, value)
    if not (0.0 <= x <= 1.0):
        raise ValueError(f"{api}: {name}={x!r} out of range; allowed: 0 <= {name} <= 1.")
    return x


def check_scene(api: str, scene: Any) -> SceneConfig:
    """A validated scene at observation angle 0 (the only angle the reduced model covers)."""
    if not isinstance(scene, SceneConfig):
        raise ValueError(
            f"{api}: scene must be an airr.scene.SceneConfig; got {type(scene).__name__}."
        )
    scene.validate()
    if scene.observation_angle_deg != 0.0:
        raise ValueError(
            f"{api}: scene.observation_angle_deg={scene.observation_angle_deg!r} is not "
            "allowed; the reduced model is valid only at observation_angle_deg=0 (oblique "
            "views need the renderer, airr.render_midair)."
        )
    return scene


def check_diffraction_a(api: str, a_val: float, k_lobes: float) -> None:
    """The lobe's truncation angle K pi / a must stay below 90 degrees (tan is finite)."""
    if a_val <= 2.0 * k_lobes:
        raise ValueError(
            f"{api}: a={a_val!r} out of range for k_lobes={k_lobes!r}; allowed: "
            f"a > 2 * k_lobes (= {2.0 * k_lobes:.6g}), so that the truncated lobe "
            "|a u| <= k_lobes * pi stays below 90 degrees."
        )


def pick_dtype_device(*values: Any) -> tuple[torch.dtype, torch.device]:
    """dtype and device of the first floating tensor among ``values`` (else float32, CPU)."""
    for v in values:
        if isinstance(v, torch.Tensor) and v.is_floating_point():
            return v.dtype, v.device
    return torch.float32, torch.device("cpu")


def as_tensor(value: Any, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """``value`` as a tensor of ``dtype`` on ``device``, keeping its autograd graph."""
    if isinstance(value, torch.Tensor):
        return value.to(dtype=dtype, device=device).reshape(value.shape)
    return torch.as_tensor(value, dtype=dtype, device=device)


def fast_fft_length(n: int) -> int:
    """The smallest integer >= n whose prime factors are 2, 3 and 5 (fast FFT sizes)."""
    n = max(int(n), 1)
    while True:
        m = n
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        if m == 1:
            return n
        n += 1


def hermite_lookup(
    x: torch.Tensor, step: float | torch.Tensor, values: torch.Tensor, slopes: torch.Tensor
) -> torch.Tensor:
    """Cubic Hermite interpolation of a table sampled at 0, step, 2 step, ...

    Args:
        x: query points (any shape), >= 0, at most ``(len(values) - 1) * step``.
        step: table spacing (same unit as ``x``); a float or a 0-d tensor (differentiable).
        values: (n,) table of the function.
        slopes: (n,) table of its derivative (per unit of ``x``).

    Returns:
        Tensor of ``x``'s shape. C1 in ``x``; differentiable in ``x``, ``step``, ``values``
        and ``slopes``. The error is O(step^4 f'''') for the value, O(step^3) for the slope.
    """
    n = values.shape[0]
    u = x / step
    i = torch.floor(u.detach()).clamp_(0, n - 2).long()
    s = u - i.to(u.dtype)
    s2 = s * s
    s3 = s2 * s
    y0 = values[i]
    y1 = values[i + 1]
    d0 = slopes[i] * step
    d1 = slopes[i + 1] * step
    return (
        (2.0 * s3 - 3.0 * s2 + 1.0) * y0
        + (s3 - 2.0 * s2 + s) * d0
        + (3.0 * s2 - 2.0 * s3) * y1
        + (s3 - s2) * d1
    )
