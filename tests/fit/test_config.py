"""Configs are tested like code: compose the real tree, instantiate every group, catch typos."""
from __future__ import annotations

import pathlib

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf
from omegaconf.errors import ConfigKeyError, ValidationError

from airr.fit.app import CONF_DIR, check_config, one_line
from airr.fit.stages import GaussNewton


def _compose(overrides=()):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="fit", overrides=list(overrides))


def test_default_config_composes_with_the_documented_defaults():
    cfg = _compose()
    assert cfg.mtf.kind == "surrogate" and cfg.data.root is None
    assert cfg.optim._target_ == "airr.fit.stages.GaussNewton"
    assert OmegaConf.is_missing(cfg, "run_name") is False


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF_DIR / "optim").glob("*.yaml")))
def test_every_optimiser_instantiates_as_a_partial(name):
    cfg = _compose([f"optim={name}"])
    factory = instantiate(cfg.optim)
    opt = factory([torch.zeros(2, requires_grad=True)])
    assert isinstance(opt, (torch.optim.Optimizer, GaussNewton))


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF_DIR / "experiment").glob("*.yaml")))
def test_every_experiment_composes_and_says_how_to_run_it(name):
    text = (CONF_DIR / "experiment" / f"{name}.yaml").read_text()
    assert text.startswith("# @package _global_")
    assert f"experiment={name}" in text  # the comment gives the command
    cfg = _compose([f"experiment={name}"])
    assert cfg.run_name == name


def test_mtf_options():
    assert _compose(["mtf=exact"]).mtf.kind == "exact"


def test_typo_and_wrong_type_fail_at_composition():
    with pytest.raises(Exception) as err:
        check_config(["stages.joint.iteratons=3"])
    assert "iteratons" in one_line(err.value)
    with pytest.raises(Exception) as err:
        check_config(["render.spp=many"])
    assert "spp" in one_line(err.value)
    with pytest.raises(Exception) as err:
        check_config(["optim=adamm"])
    assert "adamm" in one_line(err.value)


def test_sweeps_and_hydra_overrides_are_checked_by_their_first_value():
    cfg = check_config(["-m", "render.seed=1,2", "hydra/launcher=submitit_local", "mtf=surrogate,exact"])
    assert cfg.render.seed == 1 and cfg.mtf.kind == "surrogate"


@pytest.mark.parametrize(
    "launcher, target",
    [("local", "LocalLauncher"), ("slurm", "SlurmLauncher"), ("submitit_local", "LocalLauncher"), ("joblib", "JoblibLauncher")],
)
def test_launcher_configs_compose(launcher, target):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(config_name="fit", overrides=[f"hydra/launcher={launcher}"], return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith(target)
    assert cfg.hydra.run.dir == "outputs/fit/default"
