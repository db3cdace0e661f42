"""What the stray paths do to the MTF of notebook 3's scenes, with measured noise floors.

    python -m airr.bench.mtf_stray_paths [out=data/benchmarks] [scenes=[2]] [spp=256]
        [ghost_spp=512] [ghost_seeds=4] [seeds=16] [stray_spp=1024]

Run from the repository root: ``OMP_WAIT_POLICY=PASSIVE python -m airr.bench.mtf_stray_paths``
(the committed ``data/benchmarks/mtf_stray_paths.csv``; its run time and results:
docs/benchmarks.md, "Notebooks and the model-term ablation"; ``out``: another folder,
relative to the current one).
``scenes=[0,1,2]`` runs every scene of ``conf/notebooks/full.yaml`` (indices into its
``ablation.scenes``); the default is the oblique one (``[2]``), the only one where the other
beam-splitter branch carries light (at 0 degrees what it carries is within the stray render's
noise, which bounds its MTF change to about that fraction of the edge step).

For each scene (``ablation.scenes``, a and mu from its truth, 128 px over 12.8 mm), two rows
(``airr.render.stray``):

* ``surface reflection``: MTF(I + G) - MTF(I) with common random numbers, I the
  image-forming render (``spp``) and G the surface ghost (stray paths at mu = 0,
  ``ghost_spp``), over ``ghost_seeds`` seeds; the floor is the standard error of the mean;
* ``stray paths``: the full stray render (surface ghost and the other beam-splitter branch)
  against the image-forming render, both averaged over ``seeds`` seeds at ``stray_spp``;
  the floor from the two halves of the seeds.

Columns: ``max_abs_delta`` (max over 0 <= f <= 1 lp/mm of |Delta MTF|), ``f_at_max``,
``se_at_max`` (the standard error there), ``noise_floor`` (the largest standard error over the
band), ``bound`` (max of |Delta| + 2 SE: an upper bound of the true change), ``d_mean`` and
``d_mean_se`` (mean MTF below 1 lp/mm), ``luminance_change`` and its SE (Eq. 8, 2 mm margin),
``resolved`` (max |Delta| above twice the floor), seeds, spp, wall time.
"""
from __future__ import annotations

import pathlib
import time
from dataclasses import dataclass, field

import numpy as np

from airr.bench.charts import write_csv
from airr.bench.command import run_command
from airr.bench.fitting import compose
from airr.scene import config_from_mapping
from airr.render.stray import stray_path_effect, surface_reflection_effect

PROG = "python -m airr.bench.mtf_stray_paths"


@dataclass
class MtfStrayPathsSettings:
    """The scenes measured, their sample budgets, and where the CSV goes."""

    out: str = "data/benchmarks"  #: folder for mtf_stray_paths.csv
    spp: int = 256  #: image-forming renders of the surface term
    ghost_spp: int = 512  #: the surface ghost's renders
    ghost_seeds: int = 4  #: seeds of the surface term
    seeds: int = 16  #: seeds of the stray paths; even: two halves give the floor
    stray_spp: int = 1024  #: the stray and image-forming renders of the stray paths
    scenes: list[int] = field(default_factory=lambda: [2])  #: indices into ablation.scenes of conf/notebooks/full.yaml


def row_of(scene_name: str, e) -> dict:
    k = int(np.argmax(np.abs(e.delta)))
    return dict(scene=scene_name, term=e.term, max_abs_delta=e.max_abs_delta, f_at_max=float(e.frequencies[k]),
                se_at_max=float(e.delta_se[k]), noise_floor=e.noise_floor, bound=e.bound(), d_mean=e.d_mean,
                d_mean_se=e.d_mean_se, luminance_change=e.luminance_change,
                luminance_change_se=e.luminance_change_se, resolved=e.resolved(), n_seeds=len(e.seeds),
                spp=e.spp, term_spp=e.term_spp, wall_time_s=e.wall_time_s)


def main(argv: list[str] | None = None) -> int:
    """Measures and writes; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, MtfStrayPathsSettings, _run, argv, check=_check, doc=__doc__)


def _scene_specs(cfg, scenes: list[int]) -> list:
    """The entries ``scenes`` of ``cfg.ablation.scenes``.

    Raises:
        ValueError: ``scenes`` is empty or has an index outside ``ablation.scenes``.
    """
    every = list(cfg.ablation.scenes)
    if not scenes or any(not 0 <= i < len(every) for i in scenes):
        raise ValueError(f"scenes={scenes}: must be a non-empty list of indices into ablation.scenes of "
                         f"conf/notebooks/full.yaml, 0 to {len(every) - 1}")
    return [every[i] for i in scenes]


def _check(s: MtfStrayPathsSettings) -> None:
    """Refuses scene indices outside ``ablation.scenes`` and an empty list, before anything renders."""
    _scene_specs(compose("notebooks/full"), s.scenes)


def _run(args: MtfStrayPathsSettings) -> int:
    cfg = compose("notebooks/full")
    base = config_from_mapping(cfg.scene)
    truth = {t.observation_angle_deg: t for t in cfg.truth.angles}
    specs = _scene_specs(cfg, args.scenes)  # (again: under -m, Hydra runs each job without the check)
    rows, t0 = [], time.time()
    for spec in specs:
        scene = base.replace(**spec)
        name = f"L = {scene.floating_distance_mm:g} mm, {scene.observation_angle_deg:g} deg"
        a, mu = truth[scene.observation_angle_deg].a, truth[scene.observation_angle_deg].mu
        surf = surface_reflection_effect(scene, a, cfg.truth.c_mm, mu, seeds=range(args.ghost_seeds), spp=args.spp,
                                         term_spp=args.ghost_spp)
        rows.append(row_of(name, surf))
        stray = stray_path_effect(scene, a, cfg.truth.c_mm, mu, seeds=range(args.seeds), spp=args.stray_spp,
                                  term_spp=args.stray_spp)
        rows.append(row_of(name, stray))
        for r in rows[-2:]:
            print(f"{name:<22} {r['term']:<19} max|dMTF| {r['max_abs_delta']:.4f} (f {r['f_at_max']:.3f}, SE "
                  f"{r['se_at_max']:.4f}) floor {r['noise_floor']:.4f} bound {r['bound']:.4f} d mean "
                  f"{r['d_mean']:+.4f}±{r['d_mean_se']:.4f} lum {r['luminance_change']:+.2%} "
                  f"{'resolved' if r['resolved'] else 'below the floor'} ({r['wall_time_s']:.0f} s)", flush=True)
    path = write_csv(pathlib.Path(args.out) / "mtf_stray_paths.csv", rows, nan="nan")
    print(f"wrote {path} ({time.time() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
