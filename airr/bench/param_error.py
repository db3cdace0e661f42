"""The sweep's ``param_error`` column: a reduced fit per model setting on a dataset with known truth.

For each rendered setting of the sweep (spp, resolution, and with ``variants: all`` the
renderer's terms) and each fit MTF path in ``mtf_methods``, :func:`run_param_errors` runs
:func:`airr.bench.fitting.reduced_fit` with airr-fit's own config (``conf/fit.yaml``) and the
overrides that make the fit render with that setting (:func:`setting_overrides`:
``render.spp``, ``render.resolution``, ``mtf``, and ``++scene.<term>`` for the terms), on the
dataset ``data_root`` (default the bundled ``data/synthetic``; its ``ground_truth.yaml`` is
the truth). The fit covers 0 degrees and ``angles_deg``; a sweep row gets the fit's
``param_error`` (:class:`airr.bench.fitting.ParamErrors`) at the row's observation angle,
when the fit covered it, and stays empty otherwise.

The fit is on the dataset's scene and truth, not on the row's scene (its a, c_mm, mu and
geometry): the column says how well a fit that renders with the row's setting recovers a
known sheet, the MTF error how far the same setting's image is from the reference.

The analytic model is fitted at 0 degrees only, where it is valid (``model=analytic``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

from airr.model import ModelSetting

__all__ = ["PARAM_COLUMNS", "ParamErrorConfig", "fittable", "run_param_errors", "setting_overrides"]

#: Columns of ``{prefix}_param_error.csv``: one row per fit and observation angle.
PARAM_COLUMNS = (
    "setting", "kind", "spp", "resolution", "mtf_method", "observation_angle_deg",
    "a_true", "a_hat", "a_rel", "c_true_mm", "c_hat_mm", "c_rel", "mu_true", "mu_hat", "mu_abs",
    "param_error", "success", "fit_seconds", "evaluations", "dataset", "fit_overrides", "optim_gradient",
    "commit", "note",
)

#: The renderer's terms a fit takes as ``model.<name>=`` overrides.
_TERMS = ("k_lobes", "stray_paths", "effective_area", "angle_dependent_shift", "diffraction", "ray_shift")


@dataclass
class ParamErrorConfig:
    """``bench.param_error`` (``conf/bench/*.yaml``)."""

    enabled: bool = False
    data_root: Optional[str] = None  #: the dataset (manifest + ground_truth.yaml); None: data/synthetic
    angles_deg: list[float] = field(default_factory=lambda: [0.0])  #: fitted angles (0 always)
    mtf_methods: list[str] = field(default_factory=lambda: ["surrogate"])  #: airr-fit mtf= of the fits
    variants: str = "first"  #: 'first': bench.variants[0] only; 'all': every rendered variant
    fit_overrides: list[str] = field(default_factory=list)  #: more airr-fit overrides for every fit


def fittable(setting: ModelSetting) -> bool:
    """Whether airr-fit can fit with ``setting`` as it is: a rendered or analytic one (``auto``
    is resolved per scene first)."""
    return setting.kind in ("rendered", "analytic")


def setting_overrides(setting: ModelSetting, resolution: int, mtf_method: str) -> list[str]:
    """airr-fit overrides that make its renders use ``setting`` at ``resolution``.

    ``render.spp`` and ``render.resolution`` set the fit's samples and grid; the model's kind
    and terms go to ``model=<kind> model.<term>=...``.

    Raises:
        ValueError: a setting airr-fit cannot fit (:func:`fittable`).
    """
    if not fittable(setting):
        raise ValueError(f"airr.bench.setting_overrides(): kind={setting.kind!r}; allowed: rendered, analytic "
                         "(resolve 'auto' per scene first).")
    out = [f"mtf={mtf_method}", f"render.spp={int(setting.spp)}", f"render.resolution={int(resolution)}",
           f"model={setting.kind}"]
    terms = _TERMS if setting.kind == "rendered" else ("k_lobes", "effective_area", "diffraction", "ray_shift", "oversample")
    out += [f"model.{name}={_value(getattr(setting, name))}" for name in terms]
    return out


def _value(v) -> str:
    return str(v).lower() if isinstance(v, bool) else f"{v:g}" if isinstance(v, float) else str(v)


def _dataset(root: str | None):
    from airr.data.synth import TRUTH_NAME, load_truth
    from airr.fit.data import bundled_dataset_root, load_fit_data

    path = bundled_dataset_root() if root is None else Path(root).expanduser()
    return load_fit_data(path), load_truth(path / TRUTH_NAME), str(path)


def run_param_errors(
    cfg: ParamErrorConfig,
    settings: Sequence[tuple[ModelSetting, int]],
    *,
    progress: Callable[[str], None] = print,
) -> tuple[list[dict], dict[tuple[str, int, str, float], tuple[float, str]]]:
    """Fits every (setting, resolution) of ``settings`` once per MTF path in ``cfg.mtf_methods``.

    Args:
        cfg: the section.
        settings: the sweep's (rendered setting, resolution) pairs to fit.

    Returns:
        (rows of :data:`PARAM_COLUMNS`, a map (setting name, resolution, mtf method, angle)
        -> (param_error, note) for the sweep rows; NaN with the reason where a fit failed).

    Raises:
        airr.fit.FitDataError, ValueError: the dataset cannot be read or an override is bad.
    """
    from airr.bench.fitting import fit_config, git_commit, param_errors, reduced_fit
    from airr.fit.data import FitDataError

    data, truth, name = _dataset(cfg.data_root)
    angles = [0.0, *sorted({float(t) for t in cfg.angles_deg if abs(float(t)) > 1e-9}, key=abs)]
    commit = git_commit()
    rows: list[dict] = []
    found: dict[tuple[str, int, str, float], tuple[float, str]] = {}
    all_angles = angles
    for setting, res in settings:
        angles = all_angles if setting.kind == "rendered" else [0.0]  # the analytic model: 0 deg only
        for method in cfg.mtf_methods:
            overrides = [*setting_overrides(setting, res, method), *cfg.fit_overrides]
            fcfg = fit_config(overrides)
            base = {"setting": setting.name(), "kind": setting.kind,
                    "spp": setting.spp if setting.kind == "rendered" else math.nan, "resolution": res,
                    "mtf_method": method, "dataset": name, "fit_overrides": " ".join(overrides),
                    "optim_gradient": str(fcfg.optim.get("gradient", "")), "commit": commit}
            try:
                est = reduced_fit(data, fcfg, angles[1:])
                if est.resolution != res:
                    raise FitDataError(f"the dataset's grid gives a {est.resolution}-px fit, not {res} px")
            except FitDataError as exc:
                note = f"param_error: fit failed: {' '.join(str(exc).split())}"
                for t in angles:
                    found[(setting.name(), res, method, t)] = (math.nan, note)
                    rows.append({**base, "observation_angle_deg": t, "note": note})
                progress(f"  {setting.name():28s} {res}px mtf={method}: {note}")
                continue
            for t in angles:
                err = param_errors(est, truth, t)
                tt = truth.at(t)
                rows.append({**base, "observation_angle_deg": t, "a_true": tt.a, "a_hat": est.a[t], "a_rel": err.a_rel,
                             "c_true_mm": truth.c_mm, "c_hat_mm": est.c_mm, "c_rel": err.c_rel, "mu_true": tt.mu,
                             "mu_hat": est.mu[t], "mu_abs": err.mu_abs, "param_error": err.param_error,
                             "success": err.success, "fit_seconds": est.seconds, "evaluations": est.evaluations,
                             "note": ""})
                found[(setting.name(), res, method, t)] = (err.param_error, "")
            progress(f"  {setting.name():28s} {res}px mtf={method}: " + ", ".join(
                f"{t:g} deg {found[(setting.name(), res, method, t)][0]:.4f}" for t in angles)
                + f" (reduced fit {est.seconds:.1f} s)")
    return rows, found
