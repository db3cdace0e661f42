"""``airr._threads.torch_threads``: at most n threads inside the block, the caller's after it."""
from __future__ import annotations

import pytest
import torch

from airr._threads import torch_threads


def test_lowers_the_count_inside_and_restores_it_after_an_error_and_never_raises_it():
    before = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        with pytest.raises(RuntimeError, match="inside"):
            with torch_threads(1):
                assert torch.get_num_threads() == 1
                raise RuntimeError("inside")
        assert torch.get_num_threads() == 2
        torch.set_num_threads(1)
        with torch_threads(2):
            assert torch.get_num_threads() == 1  # a caller at fewer threads is left as it is
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(before)
