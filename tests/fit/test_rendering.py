"""The fit's renders (airr/fit/rendering.py): detached renders are kept and returned again,
attached ones are always made anew."""
from __future__ import annotations

import pytest
import torch
from hydra import compose, initialize_config_dir

import airr.fit.rendering as rendering
from airr.fit.app import CONF_DIR, _load_data
from airr.fit.problem import build_problem

#: A tiny inline dataset (32 px, 0 and 20 deg), as in test_models.
TINY = ["experiment=smoke", "data.inline.spp=256", "progress=false"]


@pytest.fixture(scope="module")
def problem():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="fit", overrides=TINY)
    return build_problem(_load_data(cfg), cfg)


@pytest.fixture
def counted(problem, monkeypatch):
    calls = []
    real = rendering._render

    def spy(*args):
        calls.append(args[1:])
        return real(*args)

    problem.renders.clear()
    monkeypatch.setattr(rendering, "_render", spy)
    return calls


def test_a_detached_render_is_made_once_and_equals_a_fresh_one(problem, counted):
    d = problem.shortest_mm
    with torch.no_grad():
        first = rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8)
        kept = first.clone()
        first.add_(1.0)  # the caller's copy: the kept image is not changed
        again = rendering.render(problem, 0.0, d, torch.tensor(1400.0, dtype=torch.float64), 0.5, 0.8)
    assert len(counted) == 1
    problem.renders.clear()
    fresh = rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8)
    assert len(counted) == 2
    assert torch.equal(again, fresh) and torch.equal(kept, fresh)


def test_another_value_seed_or_spp_is_another_render(problem, counted):
    d = problem.shortest_mm
    with torch.no_grad():
        base = rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8)
        rendering.render(problem, 0.0, d, 1400.0 * (1 + 1e-6), 0.5, 0.8)  # another float32 value
        rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8, seed=int(problem.scene.seed) + 1)
        rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8, spp=2 * int(problem.scene.spp))
        same = rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8, spp=int(problem.scene.spp),
                                seed=int(problem.scene.seed))  # the defaults spelled out
    assert len(counted) == 4
    assert torch.equal(same, base)


def test_a_render_with_gradients_is_always_made_and_keeps_its_graph(problem, counted):
    d = problem.shortest_mm
    with torch.no_grad():
        rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8)
    a = torch.tensor(1400.0, requires_grad=True)
    img = rendering.render(problem, 0.0, d, a, 0.5, 0.8)
    assert len(counted) == 2 and img.requires_grad
    (g,) = torch.autograd.grad(img.sum(), a)
    assert torch.isfinite(g) and float(g) != 0.0


def test_the_memo_is_bounded(problem, counted, monkeypatch):
    monkeypatch.setattr(rendering, "RENDER_MEMO_SIZE", 3)
    d = problem.shortest_mm
    with torch.no_grad():
        for k in range(5):
            rendering.render(problem, 0.0, d, 1400.0 + k, 0.5, 0.8)
        assert len(problem.renders) == 3
        rendering.render(problem, 0.0, d, 1400.0, 0.5, 0.8)  # the oldest was dropped
    assert len(counted) == 6
