"""Configs are tested like code: compose the real tree, instantiate every group, catch typos."""
from __future__ import annotations

import dataclasses
import pathlib

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate
from omegaconf import OmegaConf
from omegaconf.errors import ConfigKeyError, ValidationError

from airr.fit.app import CONF_DIR, check_config, one_line
from airr.fit.config import (
    MODEL_FIELDS_SET_BY_RENDER,
    SCENE_FIELDS_OF_THE_MODEL,
    SCENE_FIELDS_SET_BY_FIT,
    ModelConfig,
    SceneOverrides,
    misplaced_scene_key_hint,
)
from airr.fit.data import FitDataError
from airr.fit.fit_scene import requested_model, scene_changes
from airr.fit.optimiser import GaussNewton
from airr.model import ModelSetting
from airr.scene import ModelTerms, SceneConfig


def _compose(overrides=()):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="fit", overrides=list(overrides))


def test_default_config_composes_with_the_documented_defaults():
    cfg = _compose()
    assert cfg.mtf.kind == "surrogate" and cfg.data.root is None
    assert cfg.optim._target_ == "airr.fit.optimiser.GaussNewton"
    assert OmegaConf.is_missing(cfg, "run_name") is False


def test_the_default_fit_reports_the_cramer_rao_bound_and_the_schema_agrees():
    from airr.fit.config import FitOptions

    assert _compose().fit.crb is True and FitOptions().crb is True


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF_DIR / "optim").glob("*.yaml")))
def test_every_optimiser_instantiates_as_a_partial(name):
    cfg = _compose([f"optim={name}"])
    factory = instantiate(cfg.optim)
    if factory.func is GaussNewton:  # settings of airr.fit.optimiser.gauss_newton, no parameters
        assert isinstance(factory(), GaussNewton)
    else:
        assert isinstance(factory([torch.zeros(2, requires_grad=True)]), torch.optim.Optimizer)


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF_DIR / "loss").glob("*.yaml")))
def test_every_loss_sets_fit_loss_and_says_how_to_run_it(name):
    text = (CONF_DIR / "loss" / f"{name}.yaml").read_text()
    assert text.startswith("# @package _global_") and f"loss={name}" in text
    cfg = _compose([f"loss={name}"])
    assert cfg.fit.loss == name and cfg.fit.identified_rel_width == 0.05 and cfg.fit.interval_level == 0.9
    assert _compose([f"loss={name}", "fit.loss=paper"]).fit.loss == "paper"  # the field wins over the group


def test_a_typo_in_the_fit_node_is_one_line():
    with pytest.raises(Exception) as err:
        check_config(["fit.identified_rel_widht=0.1"])
    assert "identified_rel_widht" in one_line(err.value)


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


# --- scene and model groups -------------------------------------------------------------------


def test_the_default_resolved_config_is_unchanged():
    """The default fit's scene changes and model are what airr-fit used before the groups:
    the dataset's scene with a 4096-texel source texture, rendered at render.spp (32) on
    render.resolution (64) with every term but the stray paths, K = 10."""
    cfg = _compose()
    assert scene_changes(cfg) == {"source_texture_resolution": 4096}
    assert requested_model(cfg) == ModelSetting(kind="rendered", spp=32, resolution=64, k_lobes=10.0)
    assert OmegaConf.to_container(cfg.render) == {
        "resolution": 64, "spp": 32, "seed": 1, "reference_spp": 1024, "correction_rounds": 6, "correction_tol": 0.003,
        "source_spp": 64, "display_size_mm": None, "edge_blur_mm": None, "clearance_a": None,
    }


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF_DIR / "scene").glob("*.yaml")))
def test_every_scene_option_composes_and_changes_only_scene_fields(name):
    changes = scene_changes(_compose([f"scene={name}"]))
    fields = {f.name for f in dataclasses.fields(SceneConfig)}
    assert set(changes) <= fields
    SceneConfig().replace(**changes).validate()  # values a SceneConfig accepts
    expected = {"default": {"source_texture_resolution": 4096},
                "mmap": {"device": "mmap", "source_texture_resolution": 4096}}
    assert changes == expected.get(name, {})


def test_a_scene_field_changes_from_the_command_line():
    cfg = _compose(["scene.source_texture_resolution=2048", "scene.retroreflector_distance_mm=300"])
    assert scene_changes(cfg) == {"source_texture_resolution": 2048, "retroreflector_distance_mm": 300.0}
    assert scene_changes(_compose(["scene=dataset", "scene.eta=1.5"])) == {"eta": 1.5}


def test_the_scene_schema_covers_every_scene_field_once():
    """Each SceneConfig field is the scene group's, set by the fit, or a model knob: a new
    field must be placed (and the model's knobs are ModelSetting fields of the same name)."""
    ours = {f.name for f in dataclasses.fields(SceneOverrides)}
    fit = set(SCENE_FIELDS_SET_BY_FIT)
    model = set(SCENE_FIELDS_OF_THE_MODEL)
    assert not (ours & fit) and not (ours & model) and not (fit & model)
    assert ours | fit | model == {f.name for f in dataclasses.fields(SceneConfig)}
    assert model <= {f.name for f in dataclasses.fields(ModelSetting)}
    # the model's knobs are one dataclass, inherited by both (not copied field by field)
    assert model == {f.name for f in dataclasses.fields(ModelTerms)}
    assert issubclass(SceneConfig, ModelTerms) and issubclass(ModelSetting, ModelTerms)


def test_scene_overrides_are_the_scene_fields_each_optional():
    """Same names, in SceneConfig's order, Optional types and None defaults; unknown values refused."""
    import typing

    hints, scene_hints = typing.get_type_hints(SceneOverrides), typing.get_type_hints(SceneConfig)
    for f in dataclasses.fields(SceneOverrides):
        assert f.default is None
        assert hints[f.name] == typing.Optional[scene_hints[f.name]], f.name
    ours = [f.name for f in dataclasses.fields(SceneOverrides)]
    assert ours == [f.name for f in dataclasses.fields(SceneConfig) if f.name in ours]
    assert SceneOverrides(eta=1.5).changes() == {"eta": 1.5}
    assert "eta" in dataclasses.asdict(SceneOverrides()) and SceneOverrides().changes() == {}


def test_the_model_schema_is_the_model_settings_fields_less_the_renders():
    """ModelConfig's written fields have ModelSetting's names, order, types and defaults."""
    import typing

    hints, setting_hints = typing.get_type_hints(ModelConfig), typing.get_type_hints(ModelSetting)
    setting = [f for f in dataclasses.fields(ModelSetting) if f.name not in MODEL_FIELDS_SET_BY_RENDER]
    ours = dataclasses.fields(ModelConfig)
    assert [f.name for f in ours] == [f.name for f in setting]
    for f, g in zip(ours, setting):
        assert (hints[f.name], f.default) == (setting_hints[g.name], g.default), f.name
    assert issubclass(ModelConfig, ModelTerms)


def test_the_fits_samples_and_grid_have_one_place():
    """render.spp / render.resolution are the fit's; conf/model has no spp or resolution."""
    model_fields = {f.name for f in dataclasses.fields(ModelConfig)}
    assert not model_fields & {"spp", "resolution"}
    assert model_fields | {"spp", "resolution"} == {f.name for f in dataclasses.fields(ModelSetting)}
    for key, owner in (("spp=16", "render.spp"), ("resolution=32", "render.resolution")):
        with pytest.raises(Exception) as err:
            check_config([f"model.{key}"])
        hint = misplaced_scene_key_hint(one_line(err.value))
        assert hint.startswith(f"model.{key.split('=')[0]} is not the model group's in the fit: set {owner}"), hint
    with pytest.raises(FitDataError, match=r"airr-fit: render.spp=0 must be an integer >= 1"):
        requested_model(_compose(["render.spp=0"]))
    with pytest.raises(FitDataError, match=r"airr-fit: model.spp=16 is not the model group's in the fit: set render.spp"):
        requested_model(OmegaConf.create({"model": {"kind": "rendered", "spp": 16}, "render": {"spp": 32, "resolution": 64}}))
    assert requested_model(_compose(["render.resolution=null"])).resolution is None


@pytest.mark.parametrize("name", sorted(p.stem for p in (CONF_DIR / "model").glob("*.yaml")))
def test_every_model_option_composes_with_the_fits_samples_and_grid(name):
    cfg = _compose([f"model={name}"])
    setting = requested_model(cfg)
    assert setting.kind == name
    assert (setting.spp, setting.resolution) == (32, 64)  # render.spp, render.resolution
    cfg = _compose([f"model={name}", "render.spp=8", "render.resolution=32"])
    assert (requested_model(cfg).spp, requested_model(cfg).resolution) == (8, 32)
    cfg = _compose([f"model={name}", "render.spp=256", "render.resolution=null", "model.k_lobes=20"])
    assert (requested_model(cfg).spp, requested_model(cfg).resolution, requested_model(cfg).k_lobes) == (256, None, 20.0)


def test_model_auto_keeps_its_tolerance():
    assert requested_model(_compose(["model=auto", "model.tolerance=0.03"])).tolerance == 0.03


@pytest.mark.parametrize(
    "override, words",
    [
        ("scene.sourc_texture_resolution=2048", ["sourc_texture_resolution"]),
        ("scene.eta=glass", ["eta", "glass"]),
        ("scene=datset", ["datset"]),
        ("model=autoo", ["autoo", "; auto;", "analytic", "rendered"]),  # every option, 'auto' too
        ("model.sp=16", ["sp"]),
        ("model.oversample=many", ["oversample", "many"]),
        ("render.spp=many", ["spp", "many"]),
    ],
)
def test_scene_and_model_typos_fail_at_composition(override, words):
    with pytest.raises(Exception) as err:
        check_config([override])
    for w in words:
        assert w in one_line(err.value)


def test_a_model_knob_or_a_fit_field_under_scene_says_where_it_belongs():
    with pytest.raises(Exception) as err:
        check_config(["scene.k_lobes=20"])
    assert misplaced_scene_key_hint(one_line(err.value)) == "scene.k_lobes is a knob of the model: set model.k_lobes"
    with pytest.raises(Exception) as err:
        check_config(["scene.spp=64"])
    assert "render.spp" in misplaced_scene_key_hint(one_line(err.value))
    assert misplaced_scene_key_hint("Key 'foo' not in 'SceneOverrides'; full_key: scene.foo") == ""


def test_a_bad_model_value_is_refused_naming_it():
    from airr.fit.data import FitDataError

    with pytest.raises(FitDataError, match="kind='bogus' is unknown"):
        requested_model(_compose(["model.kind=bogus"]))
    with pytest.raises(FitDataError, match="stray_paths"):
        requested_model(_compose(["model=analytic", "model.stray_paths=true"]))
