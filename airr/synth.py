"""``airr-synth`` (``python -m airr.synth``): render a synthetic dataset from a ground truth.

A Hydra app over :func:`airr.data.synth.synthesize`; the config is ``conf/synth.yaml`` with
the schema :class:`SynthConfig` (registered as ``synth_schema``), so an unknown key or a wrong
type is refused. Examples::

    python -m airr.synth                                  # the bundled data/synthetic
    python -m airr.synth out=/tmp/ds spp=64 scene.resolution=64 distances_mm=[50,250]
    python -m airr.synth truth_file=my_truth.yaml out=ds overwrite=true   # the truth's angles
    python -m airr.synth truth_file=my_truth.yaml out=ds angles_deg=[0,15]  # only these

Paths: ``out`` is relative to the directory the app was started in; a relative
``truth_file`` is looked up there first, then in the repository root (in an installed
package, the copy of ``conf/`` and ``data/`` it carries; so the default
``conf/truth/default.yaml`` works from any directory). The dataset's README records the
command line.

Bad input (a config typo or wrong type, a missing or invalid truth file, a non-empty ``out``,
a bad scene) exits with status 2 and one line on stderr that names the problem; no
traceback, and nothing is written. Other failures exit with status 1, also one line
(``AIRR_DEBUG=1`` re-raises them with the traceback).
"""
from __future__ import annotations

import os
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import hydra
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from airr._cli import main_with_precheck, run_reporting_errors
from airr._resources import share_root
from airr.data.synth import LAYOUTS, NoiseConfig
from airr.scene import SceneConfig

__all__ = ["CONF_DIR", "REPO_ROOT", "SynthConfig", "main", "resolve_truth_file", "run"]

PROG = "airr-synth"
#: The folder with ``conf/`` and ``data/``: the repository root in a checkout, the installed
#: package's copy otherwise (:func:`airr._resources.share_root`); and its ``conf`` folder.
REPO_ROOT = share_root()
CONF_DIR = REPO_ROOT / "conf"


@dataclass
class SynthConfig:
    """The schema of ``conf/synth.yaml`` (see there for each field's meaning)."""

    truth_file: str = "conf/truth/default.yaml"
    out: str = "data/synthetic"
    overwrite: bool = False
    distances_mm: list[float] = field(default_factory=lambda: [50.0, 100.0, 150.0, 200.0, 250.0])
    angles_deg: Optional[list[float]] = None  #: None: every angle of the truth file
    layout: str = "stages"
    spp: int = 256
    texture_resolution: int = 4096
    seed: int = 0
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)


ConfigStore.instance().store(name="synth_schema", node=SynthConfig)


def resolve_truth_file(path: str, cwd: str | os.PathLike) -> Path:
    """An absolute truth file path: as given, else under ``cwd``, else under :data:`REPO_ROOT`.

    Raises:
        SynthError: it is in neither place.
    """
    p = Path(path).expanduser()
    if p.is_absolute():
        return p
    for base in (Path(cwd), REPO_ROOT):
        if (base / p).is_file():
            return (base / p).resolve()
    from airr.data.synth import SynthError

    raise SynthError(f"truth_file={path!r} does not exist (looked in {str(cwd)!r} and {str(REPO_ROOT)!r})")


def run(cfg: SynthConfig | DictConfig, *, cwd: str | os.PathLike | None = None, command: str | None = None):
    """Runs the app's job on a composed config; returns the written :class:`~airr.data.Dataset`.

    Raises:
        SynthError, DatasetError: bad input (nothing written).
    """
    from airr.data.synth import SynthError, load_truth, synthesize

    if isinstance(cfg, DictConfig):
        cfg = OmegaConf.to_object(cfg)
    cwd = Path(cwd or os.getcwd())
    if cfg.layout not in LAYOUTS:
        raise SynthError(f"{PROG}: layout={cfg.layout!r} is unknown; allowed: {', '.join(LAYOUTS)}")
    truth = load_truth(resolve_truth_file(cfg.truth_file, cwd))
    out = Path(cfg.out).expanduser()
    out = out if out.is_absolute() else cwd / out
    t0 = time.perf_counter()
    ds = synthesize(
        truth,
        cfg.scene,
        list(cfg.distances_mm),
        None if cfg.angles_deg is None else list(cfg.angles_deg),
        out,
        spp=cfg.spp,
        texture_resolution=cfg.texture_resolution,
        noise=cfg.noise,
        seed=cfg.seed,
        layout=cfg.layout,
        overwrite=cfg.overwrite,
        command=command,
        progress=lambda line: print(f"{PROG}: {line}", flush=True),
    )
    print(f"{PROG}: wrote {len(ds.captures)} images to {out} in {time.perf_counter() - t0:.1f} s", flush=True)
    return ds


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="synth")
def _app(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.utils import get_original_cwd

    from airr.data.manifest import DatasetError
    from airr.data.synth import SynthError

    overrides = list(HydraConfig.get().overrides.task)
    command = " ".join(["python -m airr.synth", *map(shlex.quote, overrides)])
    run_reporting_errors(PROG, lambda: run(cfg, cwd=get_original_cwd(), command=command), (SynthError, DatasetError))


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``airr-synth`` (``python -m airr.synth``); ``argv`` defaults to
    ``sys.argv[1:]``."""
    main_with_precheck(PROG, argv, _app, conf_dir=CONF_DIR, config_name="synth", job_name="synth")


if __name__ == "__main__":
    main()
