"""Stage 3 (Eq. 8) and the captures agree on the sheet's surface-reflection ghost."""
from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir

from airr.fit.app import CONF_DIR, _load_data
from airr.fit.stages import build_problem, fit_reflectance
from tests.fit.conftest import needs_mtf

pytestmark = needs_mtf

#: The smoke experiment's inline dataset (32 px; c 0.5 mm, a 1200 and mu 0.8 at 0 deg) at
#: enough samples that the ratio's noise (~0.1 %) is far below the ghost's share (1.6 %).
SMOKE = ["experiment=smoke", "data.inline.spp=256", "render.spp=64", "render.source_spp=64", "progress=false"]


def _compose(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="fit", overrides=list(overrides))


@pytest.mark.slow
def test_stage3_models_the_ghost_the_captures_hold():
    """The captures hold the ghost (surface_reflection, the default) and so does the fit's
    Eq. 8: mu comes back at the truth. A fit that leaves it out (scene.surface_reflection=
    false) on the same captures reads the ghost's 1.6 % of the ratio as mu: +0.013."""
    cfg = _compose(SMOKE)
    data = _load_data(cfg)
    assert data.scene.surface_reflection
    mu = fit_reflectance(build_problem(data, cfg), cfg, 0.0, 1200.0, 0.5, 0.5).params["mu"]
    assert mu == pytest.approx(0.8, abs=0.004)
    cfg_off = _compose(SMOKE + ["scene.surface_reflection=false"])
    problem_off = build_problem(data, cfg_off)
    assert not problem_off.scene.surface_reflection
    mu_off = fit_reflectance(problem_off, cfg_off, 0.0, 1200.0, 0.5, 0.5).params["mu"]
    assert 0.009 < mu_off - mu < 0.018, (mu, mu_off)
