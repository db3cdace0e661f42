"""Helpers of the fit's tests: running ``python -m airr.fit`` in a subprocess, datasets."""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys

import yaml

REPO = pathlib.Path(__file__).resolve().parents[2]
BUNDLED = REPO / "data" / "synthetic"


def run_cli(module: str, args: list[str], cwd: pathlib.Path, timeout: float = 1200) -> subprocess.CompletedProcess:
    """``python -m <module> args`` with this source tree first on the path (not an installed one)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def run_fit(args: list[str], cwd: pathlib.Path, timeout: float = 1200) -> subprocess.CompletedProcess:
    return run_cli("airr.fit", args, cwd, timeout)


def stderr_lines(proc: subprocess.CompletedProcess) -> list[str]:
    return [ln for ln in proc.stderr.splitlines() if ln.strip()]


def copy_dataset(dst: pathlib.Path) -> pathlib.Path:
    shutil.copytree(BUNDLED, dst)
    return dst


def edit_manifest(root: pathlib.Path, edit) -> None:
    path = root / "manifest.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def read_results(folder: pathlib.Path) -> dict:
    return json.loads((folder / "results.json").read_text())


def analytic_fit_data(
    noise: float,
    *,
    seed: int = 0,
    c_mm: float = 0.5,
    a: float = 1200.0,
    mu: float = 0.8,
    distances_mm: tuple[float, ...] = (50.0, 150.0, 250.0),
    resolution: int = 32,
    with_source: bool = True,
):
    """A small 0-degree dataset made by the reduced model (what ``model=analytic`` fits), with
    camera noise of variance ``noise^2 (I + 0.05)`` (shot + read, as the fit measures it).

    The captures' scene is the fit's own (so ``scene=dataset``): with no noise the analytic fit
    sees its own model, and every residual is the added noise. The scene has no surface
    reflection: the reduced model does not trace it, and with it on the fit would add a ghost
    to its curves that these captures do not hold.
    """
    import numpy as np

    from airr.fit.data import FitData, Observation
    from airr.reduced import render_midair_analytic
    from airr.render.api import render_source
    from airr.scene import SceneConfig

    scene = SceneConfig(resolution=resolution, spp=16, seed=3, surface_reflection=False)
    rng = np.random.default_rng(seed)
    obs = []
    for d in distances_mm:
        sc = scene.replace(floating_distance_mm=float(d))
        img = render_midair_analytic(sc, a, c_mm, mu).detach().numpy().astype(np.float64)
        img = img + noise * np.sqrt(np.clip(img, 0, None) + 0.05) * rng.standard_normal(img.shape)
        src = render_source(sc).numpy().astype(np.float64) if with_source else None
        obs.append(Observation(float(d), 0.0, img, src, sc.pixel_pitch_mm))
    return FitData(scene=scene, observations=obs, name=f"analytic dataset (noise {noise:g})").check()


#: airr-fit overrides of the analytic tests: the reduced model on the captures' own scene.
ANALYTIC_FIT = [
    "model=analytic",
    "scene=dataset",
    "render.resolution=32",
    "render.reference_spp=0",
    "render.source_spp=16",
    "stages.joint.iterations=6",
    "stages.reflectance.max_iterations=3",
    "stages.reflectance.margin_mm=1.0",
    "progress=false",
    "plots=false",
]
