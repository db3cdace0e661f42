"""airr._resources: the configs and data are found in a checkout and in an installed package,
and setup.py packages every folder of conf/ and data/ (the wheel itself: scripts/check_wheel.sh)."""
from __future__ import annotations

import importlib.util
import pathlib

import pytest

import airr._resources as res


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


def test_every_bundled_lookup_goes_through_the_resolver(repo_root, monkeypatch):
    import airr.bench.app
    import airr.fit.app
    import airr.synth
    from airr.fit.data import bundled_dataset_root
    from airr.optics import default_table_path

    monkeypatch.delenv("AIRR_RAY_SHIFT_TABLE", raising=False)
    assert airr.fit.app.CONF_DIR == airr.synth.CONF_DIR == airr.bench.app.CONF_DIR == res.CONF_DIR
    assert default_table_path() == res.data_path("ray_shift_tables.npz")
    assert bundled_dataset_root() == res.data_path("synthetic")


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
