"""airr.render.parity: the refusals of renderer_parity (checked before anything is rendered)."""
from __future__ import annotations

import numpy as np
import pytest

import airr
from airr.render.parity import renderer_parity

API = r"^airr\.render\.parity\.renderer_parity\(\): "


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(n_seeds=4), r"n_seeds=4 must be an integer >= 5$"),
        (dict(n_seeds=8.0), r"n_seeds=8\.0 must be an integer >= 5$"),
        (dict(spp=0), r"spp=0 must be an integer >= 1$"),
        (dict(spp=True), r"spp=True must be an integer >= 1$"),
        (dict(spp=np.int64(0)), r"spp=np\.int64\(0\) must be an integer >= 1$"),
    ],
)
def test_bad_counts_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=API + message):
        renderer_parity(airr.SceneConfig(resolution=16), 1000.0, 0.5, 0.8, **kwargs)
