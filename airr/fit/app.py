"""``airr-fit`` (also ``python -m airr.fit``): the Hydra app that runs the three stages.

    airr-fit                                  # the bundled dataset (data/synthetic)
    airr-fit data.root=DIR                    # the dataset in DIR
    airr-fit mtf=exact                        # the paper's MTF outside the graph + search
    airr-fit model=analytic                   # the reduced model at 0 deg (oblique: rendered)
    airr-fit model=auto                       # per capture, the cheapest model within tolerance
    airr-fit scene.source_texture_resolution=2048   # change one field of the dataset's scene
    airr-fit -m mtf=surrogate,exact           # both, as a sweep (basic launcher)
    airr-fit -m experiment=smoke hydra/launcher=submitit_local render.seed=1,2

Outputs go to the run folder (``outputs/fit/<run_name>``; sweeps: ``multirun/fit/<run_name>/<n>``):
``results.json`` (with the fit's ``scene`` and, under ``model``, the setting that imaged each
capture and why), the PNG plots, ``checkpoint.json`` and Hydra's log. Run the same command
again after a crash and it resumes from the checkpoint, ending with the same results.

Bad input (a config typo, a wrong type, a missing or unreadable dataset, captures the
stages cannot fit) ends with exit status 2 and one line on stderr that names the problem;
the run folder is then removed if it holds nothing but Hydra's own files.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import pathlib
import shutil
import sys
import time
import warnings
from typing import Any, Sequence

import hydra
from omegaconf import DictConfig, OmegaConf

import airr.fit.config  # noqa: F401  (registers the schema nodes)
from airr._cli import one_line
from airr.fit.checkpoint import CHECKPOINT_NAME, Checkpoint, config_fingerprint
from airr.fit.data import FitData, FitDataError, load_fit_data, render_inline_dataset

__all__ = ["CONF_DIR", "FitAbort", "main", "run"]

log = logging.getLogger("airr.fit")

#: The config tree: the checkout's ``conf/``, or an installed package's copy (airr._resources).
from airr._resources import CONF_DIR  # noqa: E402
APP = "airr-fit"


class FitAbort(BaseException):
    """Bad input: ``main`` prints the message as one line and exits with status 2.

    A BaseException so that it passes Hydra's job wrapper (which reports an ``Exception``
    with a traceback) and reaches :func:`main`.
    """


# ---------------------------------------------------------------------------------------------
# The job
# ---------------------------------------------------------------------------------------------


def _load_data(cfg: DictConfig) -> FitData:
    if cfg.data.get("inline") is not None:
        from airr.fit.config import InlineDataConfig

        try:
            spec = OmegaConf.merge(OmegaConf.structured(InlineDataConfig), cfg.data.inline)
        except Exception as err:  # omegaconf validation errors
            raise FitDataError(f"{APP}: data.inline: {one_line(err)}") from None
        return render_inline_dataset(OmegaConf.to_container(spec, resolve=True))
    return load_fit_data(cfg.data.root)


def _clean_failed_run(out: pathlib.Path) -> None:
    """Removes a run folder that holds only what Hydra wrote for this job (config, log)."""
    try:
        names = {p.name for p in out.iterdir()}
    except OSError:
        return
    if names <= {".hydra", f"{APP}.log", "app.log"}:
        shutil.rmtree(out, ignore_errors=True)


def run(cfg: DictConfig) -> dict[str, Any]:
    """The job: load, fit the three stages with checkpoints, write results and plots.

    Returns:
        The results dict (also written to ``results.json``).

    Raises:
        FitAbort: on bad input, with a one-line message.
    """
    from hydra.core.hydra_config import HydraConfig

    t_start = time.perf_counter()
    out = pathlib.Path(HydraConfig.get().runtime.output_dir)
    warnings.filterwarnings("ignore", message="Converting a tensor with requires_grad")
    resolved = OmegaConf.to_container(cfg, resolve=True)
    # read (never written) before the models are resolved: model=auto's picks resume from it
    ckpt = Checkpoint(out, config_fingerprint(resolved), resume=bool(cfg.resume))
    try:
        from airr.fit.stages import build_problem

        data = _load_data(cfg)
        problem = build_problem(data, cfg, known_models=ckpt.get("models"))
    except (FitDataError, ValueError, OSError) as err:
        if not (out / CHECKPOINT_NAME).exists():
            _clean_failed_run(out)
        raise FitAbort(one_line(err)) from None
    t_load = time.perf_counter() - t_start
    log.info(
        "%s: %d captures; fit renders %d^2 px at %d spp (reference %d), mtf=%s, model=%s",
        data.name,
        len(data.observations),
        problem.scene.resolution,
        problem.scene.spp,
        problem.reference_spp,
        problem.mtf_kind,
        problem.model_requested,
    )
    from airr.fit.models import describe, model_records

    for line in describe(problem.models):
        log.info("%s", line)
    if problem.model_requested == "auto":
        if ckpt.get("models"):
            log.info("model=auto: the picks recorded in %s, not chosen again", ckpt.path)
        else:
            ckpt.put("models", model_records(problem.models))
    try:
        results = _fit_all(problem, cfg, ckpt)
    except FitDataError as err:
        raise FitAbort(one_line(err)) from None
    results["timings_s"]["load"] = t_load
    results["timings_s"]["total_this_process"] = time.perf_counter() - t_start
    results["resumed"] = ckpt.resumed
    results["config"] = resolved
    results["dataset"] = data.name
    results["scene"] = dataclasses.asdict(problem.scene)
    results["model"] = {
        "requested": problem.model_requested,
        "captures": [pm.to_dict() for pm in problem.models.values()],
    }
    from airr.fit.outputs import write_plots, write_results

    write_results(out, results)
    if cfg.plots:
        write_plots(out, results)
    log.info(
        "c_mm=%.5g; %s; results in %s (%.1f s)",
        results["c_mm"],
        ", ".join(f"{r['observation_angle_deg']:g} deg: a={r['a']:.5g} mu={r['mu']:.4f}" for r in results["angles"]),
        out,
        results["timings_s"]["total_this_process"],
    )
    return results


def _fit_all(problem: Any, cfg: DictConfig, ckpt: Checkpoint) -> dict[str, Any]:
    from tqdm.auto import tqdm

    from airr.fit.stages import StageResult, blur_mtf, fit_angle, fit_joint, fit_reflectance, rendered_curve, mean_mtf

    init = cfg.retroreflector
    angles = problem.angles_deg
    steps = 1 + sum(1 for t in angles if abs(t) > 1e-9) + len(angles)
    outer = tqdm(total=steps, desc="airr-fit stages", disable=not cfg.progress, leave=True, file=sys.stderr)

    def bar(desc: str) -> tuple[Any, Any]:
        inner = tqdm(desc=desc, disable=not cfg.progress, leave=False, file=sys.stderr, unit="eval")

        def progress(i: int, loss: float) -> None:
            inner.update(1)
            inner.set_postfix(loss=f"{loss:.3e}")

        return inner, progress

    # Stage 1 -----------------------------------------------------------------------------
    rec = ckpt.get("joint")
    if rec is None:
        inner, progress = bar("stage 1: a, c_mm at 0 deg")
        res = fit_joint(problem, cfg, float(init.a), float(init.c_mm), progress)
        inner.close()
        ckpt.put("joint", res.to_dict())
        log.info("stage 1: a=%.5g c_mm=%.5g loss=%.3e (%.1f s)", res.params["a"], res.params["c_mm"], res.loss, res.seconds)
    else:
        res = StageResult.from_dict(rec)
    joint = res
    outer.update(1)
    a0, c_mm = joint.params["a"], joint.params["c_mm"]

    # Stage 2 -----------------------------------------------------------------------------
    per_angle: dict[float, StageResult] = {}
    a_prev = a0  # warm start: each angle from the nearest one fitted before it
    for angle in sorted(angles, key=abs):
        if abs(angle) < 1e-9:
            per_angle[angle] = StageResult(
                params={"a": a0}, loss=joint.components.get("eq6", math.nan), method="stage 1"
            )
            continue
        rec = ckpt.get("per_angle", angle)
        if rec is None:
            inner, progress = bar(f"stage 2: a at {angle:g} deg")
            r2 = fit_angle(problem, cfg, angle, a_prev, c_mm, progress)
            inner.close()
            ckpt.put("per_angle", r2.to_dict(), angle)
            log.info("stage 2 (%g deg): a=%.5g loss=%.3e (%.1f s)", angle, r2.params["a"], r2.loss, r2.seconds)
        else:
            r2 = StageResult.from_dict(rec)
        per_angle[angle] = r2
        a_prev = r2.params["a"]
        outer.update(1)

    # Stage 3 -----------------------------------------------------------------------------
    refl: dict[float, StageResult] = {}
    for angle in angles:
        rec = ckpt.get("reflectance", angle)
        if rec is None:
            inner, progress = bar(f"stage 3: mu at {angle:g} deg")
            r3 = fit_reflectance(problem, cfg, angle, per_angle[angle].params["a"], c_mm, float(init.mu), progress)
            inner.close()
            ckpt.put("reflectance", r3.to_dict(), angle)
            log.info("stage 3 (%g deg): mu=%.5f loss=%.3e (%.1f s)", angle, r3.params["mu"], r3.loss, r3.seconds)
        else:
            r3 = StageResult.from_dict(rec)
        refl[angle] = r3
        outer.update(1)
    outer.close()

    # Curves behind the plots (fit renders at the estimates, corrected) -----------------------
    import torch

    items = []
    fitted_means, measured_means = [], []
    with torch.no_grad():
        pts = [(0.0, d) for d in problem.distances_mm] + [
            (t, problem.shortest_mm) for t in angles if abs(t) > 1e-9
        ]
        for angle, dist in pts:
            a = per_angle[angle].params["a"]
            # reported without the fit's source blur: the captures' MTF and the sharp edge's
            g = torch.from_numpy(blur_mtf(problem, angle))
            y = rendered_curve(problem, angle, dist, a, c_mm) / g
            t = problem.target(angle, dist)
            m = torch.from_numpy(t.mtf) / g
            items.append(
                {
                    "observation_angle_deg": angle,
                    "floating_distance_mm": dist,
                    "measured": m.tolist(),
                    "fitted": y.tolist(),
                    "measured_mean_mtf": float(mean_mtf(problem.frequencies, m)),
                    "fitted_mean_mtf": float(mean_mtf(problem.frequencies, y)),
                }
            )
            if abs(angle) < 1e-9:
                fitted_means.append(items[-1]["fitted_mean_mtf"])
                measured_means.append(items[-1]["measured_mean_mtf"])
    return {
        "c_mm": c_mm,
        "angles": [
            {"observation_angle_deg": t, "a": per_angle[t].params["a"], "mu": refl[t].params["mu"]} for t in angles
        ],
        "losses": {
            "stage1": {"total": joint.loss, **joint.components},
            "stage2": {f"{t:g}": per_angle[t].loss for t in angles},
            "stage3": {f"{t:g}": refl[t].loss for t in angles},
        },
        "loss_history": {
            "stage 1": joint.history,
            **{f"stage 2 ({t:g} deg)": per_angle[t].history for t in angles if per_angle[t].history},
            **{f"stage 3 ({t:g} deg)": refl[t].history for t in angles},
        },
        "timings_s": {
            "stage1": joint.seconds,
            "stage2": {f"{t:g}": per_angle[t].seconds for t in angles},
            "stage3": {f"{t:g}": refl[t].seconds for t in angles},
        },
        "methods": {"stage1": joint.method, "stage2": {f"{t:g}": per_angle[t].method for t in angles}},
        "curves": {
            "frequencies_lpmm": problem.frequencies.tolist(),
            "items": items,
            "mean_mtf_lines": {
                "floating_distances_mm": problem.distances_mm,
                "measured": measured_means,
                "fitted": fitted_means,
            },
        },
    }


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="fit")
def _hydra_app(cfg: DictConfig) -> None:
    run(cfg)


# ---------------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------------

_FLAGS_WITH_VALUE = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
                     "--config-dir", "-cd", "--info", "-i", "--experimental-rerun"}


def _overrides(argv: Sequence[str]) -> list[str]:
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
            continue
        if arg.startswith("-"):
            skip = arg in _FLAGS_WITH_VALUE and "=" not in arg and arg not in ("--info", "-i")
            continue
        out.append(arg)
    return out


def check_config(argv: Sequence[str]) -> DictConfig:
    """Composes the config for ``argv`` (first value of each sweep) to validate it up front.

    Raises:
        Hydra's or OmegaConf's error for a typo, a wrong type or an unknown group option.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides=_overrides(argv))
    single = []
    for o in parsed:
        key = o.get_key_element()
        if key.lstrip("+~").startswith("hydra"):
            continue
        if o.is_sweep_override():
            first = next(iter(o.sweep_string_iterator()), None)
            if first is None:
                continue
            single.append(f"{key}={first}")
        else:
            single.append(o.input_line)
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3", job_name=APP):
            return compose(config_name="fit", overrides=single)
    finally:
        GlobalHydra.instance().clear()


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point of ``airr-fit``: validates the overrides, then runs Hydra.

    Returns the exit status (0, or 2 for bad input with one line on stderr).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if not any(a in ("--help", "-h", "--hydra-help") or a.startswith("--cfg") or a.startswith("--info") for a in args):
        try:
            cfg = check_config(args)
        except Exception as err:  # composition, validation, parse errors
            from airr.fit.config import misplaced_scene_key_hint

            msg = one_line(err)
            hint = misplaced_scene_key_hint(msg)
            print(f"{APP}: error: config: {msg}{'; ' + hint if hint else ''}", file=sys.stderr)
            return 2
        try:
            from airr.fit.stages import requested_model

            requested_model(cfg)
        except ValueError as err:  # a model knob out of range (model.kind=..., render.spp=0)
            msg = str(err)
            msg = msg[len(APP) + 2 :] if msg.startswith(f"{APP}: ") else msg
            print(f"{APP}: error: config: {msg}", file=sys.stderr)
            return 2
    old = sys.argv
    sys.argv = [APP, *args]
    try:
        _hydra_app()
    except FitAbort as err:
        msg = str(err)
        msg = msg[len(APP) + 2 :] if msg.startswith(f"{APP}: ") else msg
        print(f"{APP}: error: {msg}", file=sys.stderr)
        return 2
    finally:
        sys.argv = old
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
