"""airr._resources: the configs and data are found in a checkout and in an installed package,
every app finds its configs through it, and setup.py packages every folder of conf/ and data/
(the wheel itself, every app run from it: scripts/check_wheel.sh)."""
from __future__ import annotations

import importlib
import importlib.util
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tomllib

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

import airr._resources as res

#: Every console app (pyproject.toml's [project.scripts]): its module, its primary config and
#: the overrides that config needs to compose (ingest has no default folders).
APPS = {
    "airr-bench": ("airr.bench.app", "bench", []),
    "airr-fit": ("airr.fit.app", "fit", []),
    "airr-ingest": ("airr.ingest", "ingest", ["in=photos", "out=dataset"]),
    "airr-plan": ("airr.plan", "plan", []),
    "airr-precompensate": ("airr.use.precompensate_app", "precompensate",
                           ["results=results.json", "image=picture.png", "width_mm=25.6", "out=out"]),
    "airr-render": ("airr.use.render_app", "render",
                    ["results=results.json", "image=picture.png", "width_mm=25.6", "out=out"]),
    "airr-synth": ("airr.synth", "synth", []),
}


def _installed_tree(tmp_path: pathlib.Path) -> pathlib.Path:
    """A site-packages-like folder: airr/ with _share/conf and _share/data, no checkout around it."""
    pkg = tmp_path / "site" / "airr"
    (pkg / "_share" / "conf" / "truth").mkdir(parents=True)
    (pkg / "_share" / "conf" / "truth" / "default.yaml").write_text("c_mm: 0.5\n")
    (pkg / "_share" / "data" / "synthetic").mkdir(parents=True)
    return pkg


def test_a_checkout_uses_its_own_conf_and_data(repo_root):
    assert res.share_root() == repo_root
    assert res.checkout_root() == repo_root
    assert res.conf_dir() == res.CONF_DIR == repo_root / "conf"
    assert (res.conf_dir() / "fit.yaml").is_file()
    assert (res.data_path("synthetic") / "manifest.yaml").is_file()
    assert res.resource_path("conf/truth/default.yaml") == repo_root / "conf" / "truth" / "default.yaml"


def test_every_bundled_data_lookup_goes_through_the_resolver(repo_root, monkeypatch):
    from airr.fit.data import bundled_dataset_root
    from airr.optics import default_table_path

    monkeypatch.delenv("AIRR_RAY_SHIFT_TABLE", raising=False)
    assert default_table_path() == res.data_path("ray_shift_tables.npz")
    assert bundled_dataset_root() == res.data_path("synthetic")


def test_the_app_table_is_every_console_script(repo_root):
    scripts = tomllib.loads((repo_root / "pyproject.toml").read_text())["project"]["scripts"]
    assert {name: target.split(":")[0] for name, target in scripts.items()} == {k: v[0] for k, v in APPS.items()}
    assert set(target.split(":")[1] for target in scripts.values()) == {"main"}


@pytest.mark.parametrize("app", sorted(APPS))
def test_each_app_composes_its_config_from_the_resolver(app):
    module, config_name, overrides = APPS[app]
    mod = importlib.import_module(module)
    assert mod.CONF_DIR == res.conf_dir()
    with initialize_config_dir(config_dir=str(mod.CONF_DIR), version_base="1.3", job_name=config_name):
        cfg = compose(config_name=config_name, overrides=overrides)
    assert type(OmegaConf.to_object(cfg)).__module__.startswith("airr.")  # the app's schema, not a plain dict


#: Run in a copy of the package installed elsewhere: each app's module and the config Hydra
#: composes through the app's own entry point (``--cfg job``), with its CONF_DIR.
_INSTALLED_APPS = """
import contextlib, io, json, pathlib, sys
import airr, airr._resources as res
apps = json.loads(sys.argv[1])
found = {"airr": airr.__file__, "checkout_root": str(res.checkout_root()), "conf_dir": str(res.conf_dir())}
for app, (module, config_name, overrides) in apps.items():
    mod = __import__(module, fromlist=["main"])
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        mod.main(["--cfg", "job", *overrides])
    found[app] = {"CONF_DIR": str(mod.CONF_DIR), "cfg_job": out.getvalue()}
print(json.dumps(found))
"""


@pytest.mark.slow
def test_every_app_finds_its_configs_in_an_installed_copy(repo_root, tmp_path):
    """A copy of airr/ in a site-packages-like folder, with conf/ and data/ in its _share/ and no
    checkout around it: a path built from an app's ``__file__`` (``<site>/conf``) misses them."""
    pkg = tmp_path / "site" / "airr"
    shutil.copytree(repo_root / "airr", pkg, ignore=shutil.ignore_patterns("__pycache__", "_share"))
    (pkg / "_share").mkdir()
    for top in ("conf", "data"):
        (pkg / "_share" / top).symlink_to(repo_root / top, target_is_directory=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "HYDRA_FULL_ERROR")}
    env["PYTHONPATH"] = str(tmp_path / "site")  # before site-packages (and the editable install's finder)
    proc = subprocess.run([sys.executable, "-c", _INSTALLED_APPS, json.dumps(APPS)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    found = json.loads(proc.stdout.strip().splitlines()[-1])
    assert found["airr"] == str(pkg / "__init__.py") and found["checkout_root"] == "None"
    assert found["conf_dir"] == str(pkg / "_share" / "conf")
    for app, (module, config_name, _) in APPS.items():
        assert found[app]["CONF_DIR"] == found["conf_dir"], app
        importlib.import_module(module)  # registers the app's schemas here too, whatever ran before
        with initialize_config_dir(config_dir=str(res.conf_dir()), version_base="1.3", job_name=config_name):
            here = OmegaConf.to_yaml(compose(config_name=config_name, overrides=APPS[app][2]))
        assert found[app]["cfg_job"].strip() == here.strip(), app  # the same config as the checkout's


def test_an_installed_package_uses_its_share_folder(tmp_path, monkeypatch):
    pkg = _installed_tree(tmp_path)
    monkeypatch.setattr(res, "_package_dir", lambda: pkg)
    assert res.share_root() == pkg / "_share"
    assert res.checkout_root() is None  # git describe must not look at a folder around site-packages
    assert res.conf_dir() == pkg / "_share" / "conf"
    assert res.data_path("synthetic", "manifest.yaml") == pkg / "_share" / "data" / "synthetic" / "manifest.yaml"
    assert res.resource_path("conf/truth/default.yaml").read_text() == "c_mm: 0.5\n"


def test_the_installed_copy_wins_over_a_folder_around_it(tmp_path, monkeypatch):
    pkg = _installed_tree(tmp_path)
    (pkg.parent / "conf").mkdir()  # e.g. a venv inside some project that has its own conf/
    monkeypatch.setattr(res, "_package_dir", lambda: pkg)
    assert res.share_root() == pkg / "_share"


def test_an_install_without_its_files_says_so(tmp_path, monkeypatch):
    pkg = tmp_path / "site" / "airr"
    pkg.mkdir(parents=True)
    monkeypatch.setattr(res, "_package_dir", lambda: pkg)
    with pytest.raises(RuntimeError, match=r"^airr: bundled files not found: no 'conf' folder in '.*_share'"):
        res.share_root()


@pytest.mark.parametrize("bad", ["/etc/passwd", "notes/x.yaml", ""])
def test_resource_path_refuses_paths_outside_conf_and_data(bad):
    with pytest.raises(ValueError, match=rf"^airr._resources.resource_path\(\): '{bad}' is not a path under conf/ or data/"):
        res.resource_path(bad)


def test_setup_packages_every_folder_of_conf_and_data_but_benchmarks(repo_root, tmp_path):
    spec = importlib.util.spec_from_file_location("airr_setup", repo_root / "setup.py")
    setup = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(setup)  # not __main__: defines share_packages, builds nothing
    for d in ("conf/bench", "conf/.hidden", "data/real/site a-1", "data/benchmarks/old", "data/__pycache__"):
        (tmp_path / d).mkdir(parents=True)
    packages, package_data = setup.share_packages(tmp_path)
    assert packages == ["airr._share.conf", "airr._share.conf.bench", "airr._share.data", "airr._share.data.real",
                        "airr._share.data.real.site a-1"]
    assert all(package_data[p] == ["*"] for p in packages)
    # the real tree: every folder a file could be added to (conf/ingest.yaml, data/real/...) is listed
    packages, _ = setup.share_packages(repo_root)
    folders = {"airr._share." + ".".join(p.relative_to(repo_root).parts)
               for top in ("conf", "data") for p in [repo_root / top, *(repo_root / top).rglob("*")]
               if p.is_dir() and "benchmarks" not in p.parts and "__pycache__" not in p.parts
               and not any(x.startswith(".") for x in p.relative_to(repo_root).parts)}
    assert set(packages) == folders and "airr._share.data.synthetic" in folders
