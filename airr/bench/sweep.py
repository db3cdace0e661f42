"""Measure one model setting: wall time, peak memory and MTF error against a reference.

:func:`measure_setting` renders one image of a scene with one :class:`~airr.model.ModelSetting`
(after a warm-up call that compiles and caches kernels, which is not timed), measures its MTF
with each requested estimator and returns one row per estimator (:data:`COLUMNS`). The
reference is :func:`airr.model.measure_reference` at the same resolution (same ROI, same
estimator: compare like with like, docs/design-notes.md, section 4).

Memory: ``peak_rss_mb`` is the largest resident set size of the whole process (Linux
``/proc/self/statm``) sampled every 5 ms by a thread during the untimed warm-up call
(which compiles the kernels; the sampling thread slowed a timed render several-fold,
measured), and
``rss_delta_mb`` that peak minus the resident size just before them: what the call itself
added (Dr.Jit and torch allocate outside Python, so tracemalloc would miss them). The
process-wide ``ru_maxrss`` would only ever grow across a sweep.

Times (s, median of ``repeats``): ``render_time_s`` the primal image, ``mtf_time_s`` the
estimator on it, ``wall_time_s`` their sum, ``grad_time_s`` one gradient pass (the image
with the AD graph, the surrogate MTF's mean below f_max, backward to a, c_mm and mu;
only with ``gradient=True``, empty otherwise).
"""
from __future__ import annotations

import math
import os
import statistics
import threading
import time
import warnings
from dataclasses import asdict
from typing import Callable

import numpy as np
import torch

from airr.model import ModelSetting, ReferenceMTF, measure_mtf, render
from airr.scene import DisplayEdgeWarning, SceneConfig

__all__ = ["COLUMNS", "SETTING_COLUMNS", "PeakRSS", "measure_setting", "rss_mb"]

#: The ModelSetting fields recorded per row (``label`` is replaced by ``setting``, the name).
SETTING_COLUMNS = (
    "kind", "spp", "resolution", "k_lobes", "stray_paths", "effective_area", "angle_dependent_shift",
    "diffraction", "ray_shift", "oversample",
)
#: Every column of a sweep row, in CSV order.
COLUMNS = (
    "scene", "observation_angle_deg", "floating_distance_mm", "a", "c_mm", "mu", "setting",
    *SETTING_COLUMNS, "mtf_method", "render_time_s", "mtf_time_s", "wall_time_s", "grad_time_s",
    "peak_rss_mb", "rss_delta_mb", "mtf_error", "ref_noise_floor", "reference", "param_error", "note",
)

_PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20 if hasattr(os, "sysconf") else 4096 / 2**20


def rss_mb() -> float:
    """The process's resident set size now (MB), NaN where /proc is not available."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * _PAGE_MB
    except (OSError, ValueError, IndexError):
        return math.nan


class PeakRSS:
    """Context manager: ``peak_mb`` (largest RSS sampled every ``interval_s``) and
    ``start_mb`` (RSS on entry) of the process while the block runs."""

    def __init__(self, interval_s: float = 0.005):
        self.interval_s = interval_s
        self.start_mb = math.nan
        self.peak_mb = math.nan
        self._stop = threading.Event()

    def _poll(self) -> None:
        while not self._stop.is_set():
            self.peak_mb = max(self.peak_mb, rss_mb())
            self._stop.wait(self.interval_s)

    def __enter__(self) -> "PeakRSS":
        self.start_mb = self.peak_mb = rss_mb()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        self.peak_mb = max(self.peak_mb, rss_mb())


def _median_time(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def measure_setting(
    setting: ModelSetting,
    scene: SceneConfig,
    a: float,
    c_mm: float,
    mu: float,
    reference: dict[str, ReferenceMTF],
    *,
    scene_name: str = "",
    repeats: int = 1,
    gradient: bool = False,
    f_max: float = 1.0,
) -> list[dict]:
    """Rows of :data:`COLUMNS` for one setting, one per estimator in ``reference``.

    Args:
        setting: the setting to measure (its resolution None: the scene's).
        scene: the scene (geometry, camera, source).
        a, c_mm, mu: the sheet's parameters.
        reference: estimator name (``exact`` / ``surrogate``) -> its measured reference at this
            setting's resolution.
        scene_name: the scene's label in the table.
        repeats: timed calls per measurement (the median is kept).
        gradient: also time a gradient pass.
        f_max: the band of the MTF error (lp/mm).

    Raises:
        ValueError: the setting cannot image the scene, or a reference's resolution differs.
    """
    why = setting.why_invalid(scene)
    if why is not None:
        raise ValueError(f"airr.bench.measure_setting(): {setting.name()!r} cannot image scene {scene_name!r}: {why}.")
    applied = setting.apply(scene)
    pitch = applied.pixel_pitch_mm
    for name, ref in reference.items():
        if abs(ref.pixel_pitch_mm - pitch) > 1e-12:
            raise ValueError(
                f"airr.bench.measure_setting(): the {name} reference has pitch {ref.pixel_pitch_mm!r} mm, the "
                f"setting {pitch!r} mm; measure the reference at the setting's resolution."
            )

    def primal() -> torch.Tensor:
        with torch.no_grad():
            return render(setting, scene, a, c_mm, mu)

    def grad_pass() -> None:
        from airr.mtf import surrogate_mtf

        p = [torch.tensor(float(v), requires_grad=True) for v in (a, c_mm, mu)]
        img = render(setting, scene, *p)
        surrogate_mtf(img.to(torch.float64), pitch).mean_mtf(f_max).backward()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DisplayEdgeWarning)  # about gradients near the edge: timing only
        with PeakRSS() as mem:  # the warm-up call (kernels compiled and cached), not timed
            primal()
        t_render, img = _median_time(primal, repeats)
        t_grad = math.nan
        if gradient:
            grad_pass()
            t_grad, _ = _median_time(grad_pass, repeats)
    fields = asdict(setting)
    rows = []
    for method, ref in reference.items():
        try:
            t_mtf, (f, m) = _median_time(lambda: measure_mtf(img, pitch, method), repeats)
            error, note = ref.error(np.asarray(f), np.asarray(m)), ""
        except ValueError as exc:  # too noisy to find the edge: recorded, not hidden
            t_mtf, error, note = math.nan, math.nan, f"MTF not measurable: {' '.join(str(exc).split())}"
        row = {
            "scene": scene_name,
            "observation_angle_deg": scene.observation_angle_deg,
            "floating_distance_mm": scene.floating_distance_mm,
            "a": a,
            "c_mm": c_mm,
            "mu": mu,
            "setting": setting.name(),
            **{k: fields[k] for k in SETTING_COLUMNS},
            "mtf_method": method,
            "render_time_s": t_render,
            "mtf_time_s": t_mtf,
            "wall_time_s": t_render + (0.0 if math.isnan(t_mtf) else t_mtf),
            "grad_time_s": t_grad,
            "peak_rss_mb": mem.peak_mb,
            "rss_delta_mb": mem.peak_mb - mem.start_mb,
            "mtf_error": error,
            "ref_noise_floor": ref.noise_floor,
            "reference": ref.setting.name(),
            "param_error": math.nan,
            "note": note,
        }
        row["resolution"] = applied.resolution
        if setting.kind == "analytic":
            row["spp"] = math.nan  # no samples: the analytic model is deterministic
        rows.append(row)
    return rows
