"""The retroreflector's fitted parameters as an ``nn.Module`` (shared by the renderers)."""
from __future__ import annotations

import math

import torch
from torch import nn


class RetroreflectorParameters(nn.Module):
    """a, c_mm and mu kept in range by their parametrisation.

    a = exp(log_a), c_mm = exp(log_c_mm) (both > 0) and mu = sigmoid(logit_mu) (0 < mu < 1);
    the plain values are the properties :attr:`a`, :attr:`c_mm`, :attr:`mu` (0-d tensors in
    the graph). Subclasses add ``forward``.

    Args:
        a: initial diffraction lobe parameter (1/rad), finite and > 0.
        c_mm: initial corner size (mm), finite and > 0.
        mu: initial retroreflectance, 0 < mu < 1 (the logit needs an open interval).
        api: the name errors start with.
        dtype: the parameters' dtype.

    Raises:
        ValueError: naming the bad argument and the allowed range.
    """

    def __init__(
        self, a: float, c_mm: float, mu: float, *, api: str, dtype: torch.dtype = torch.float32
    ) -> None:
        super().__init__()
        values = {}
        for name, value in (("a", a), ("c_mm", c_mm), ("mu", mu)):
            try:
                values[name] = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{api}: {name}={value!r} must be a number.") from None
        for name in ("a", "c_mm"):
            if not (math.isfinite(values[name]) and values[name] > 0.0):
                raise ValueError(f"{api}: {name}={values[name]!r} out of range; allowed: a finite number > 0.")
        mu_val = values["mu"]
        if not 0.0 < mu_val < 1.0:
            raise ValueError(f"{api}: mu={mu_val!r} out of range; allowed: 0 < mu < 1 (it is stored as a logit).")
        self.log_a = nn.Parameter(torch.tensor(math.log(values["a"]), dtype=dtype))
        self.log_c_mm = nn.Parameter(torch.tensor(math.log(values["c_mm"]), dtype=dtype))
        self.logit_mu = nn.Parameter(torch.tensor(math.log(mu_val / (1.0 - mu_val)), dtype=dtype))

    @property
    def a(self) -> torch.Tensor:
        """Diffraction parameter a (1/rad), 0-d tensor."""
        return self.log_a.exp()

    @property
    def c_mm(self) -> torch.Tensor:
        """Corner size c (mm), 0-d tensor."""
        return self.log_c_mm.exp()

    @property
    def mu(self) -> torch.Tensor:
        """Retroreflectance mu, 0-d tensor in (0, 1)."""
        return torch.sigmoid(self.logit_mu)

    def extra_repr(self) -> str:
        return f"a={self.a.item():.4g}, c_mm={self.c_mm.item():.4g}, mu={self.mu.item():.4g}"
