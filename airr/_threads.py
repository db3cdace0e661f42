"""torch's intra-op thread count for a block, put back after it (imports torch only).

Small torch work (a fit's 64^2 images and 20 frequencies, the surrogate's edge fit of ~800
calls on small tensors) pays more for the hand-off to a second OpenMP thread than it gains,
and on a shared machine torch's threads spin against Dr.Jit's and other processes': the fit,
the Cramer-Rao bound and the surrogate's own edge fit run on fewer threads with this.
"""
from __future__ import annotations

import contextlib
from typing import Iterator

import torch

__all__ = ["torch_threads"]


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Runs the block with at most ``n`` torch intra-op threads and puts the caller's number
    back (also after an error); a caller already at ``n`` or fewer is left as it is."""
    before = torch.get_num_threads()
    if before <= int(n):
        yield
        return
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)
