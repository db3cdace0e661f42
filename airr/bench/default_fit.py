"""Benchmark of ``airr-fit``: wall time of the default run and its accuracy against the truth.

    python -m airr.bench.default_fit                        # default airr-fit on data/synthetic
    python -m airr.bench.default_fit synth=true             # + a fresh airr-synth dataset, other truth
    python -m airr.bench.default_fit synth=true weak=true   # + also the weakly identified truth
    python -m airr.bench.default_fit 'fit_overrides=["optim.gradient=autograd"]'   # extra airr-fit overrides
    python -m airr.bench.default_fit mtf=exact              # the paper's MTF path (search) instead
    python -m airr.bench.default_fit model=analytic         # model=analytic (0 deg; oblique: rendered)
    python -m airr.bench.default_fit model=auto             # model=auto (per capture, within tolerance)
    python -m airr.bench.default_fit record=out.json        # also write the figures as JSON

``fit_overrides`` is a list of airr-fit overrides; each one is quoted inside the list (Hydra's
grammar reads an unquoted ``=`` there as an error), e.g.
``'fit_overrides=["render.spp=8","render.resolution=null"]'``; airr-fit refuses a bad one
before it fits (exit status 2, one line).

Each fit runs as the user would (``python -m airr.fit``, a fresh process, no checkpoint to
resume; the child imports the same airr as this process). Prints the wall time, the child's CPU time (every thread: on a quiet machine the wall time
cannot exceed it, so it bounds the quiet wall time from a loaded machine), the load average
(the machine may be shared: wall times are noisy then) and per-parameter errors against the ground truth with the acceptance
tolerances (a within 3 %, c_mm within 5 %, mu within 0.01).
"""
from __future__ import annotations

import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field

import yaml

import airr
from airr._resources import data_path
from airr.bench.command import run_command

PROG = "python -m airr.bench.default_fit"
#: The folder that holds the imported ``airr`` package: put first on the children's path.
PACKAGE_PARENT = pathlib.Path(airr.__file__).resolve().parents[1]
OTHER_TRUTH = """# A ground truth unlike the bundled one (for the acceptance tolerances below):
# larger corners, a narrower lobe, a brighter sheet.
c_mm: 0.62
angles:
  - {observation_angle_deg: 0, a: 1550, mu: 0.88}
  - {observation_angle_deg: 10, a: 1500, mu: 0.87}
  - {observation_angle_deg: 20, a: 1420, mu: 0.85}
  - {observation_angle_deg: 30, a: 1300, mu: 0.81}
  - {observation_angle_deg: 40, a: 1150, mu: 0.75}
"""
#: A truth where c is weakly identified: small corners under a wide lobe (cut-off at
#: 0.81 lp/mm at the shortest distance). Its c error follows the captures' noise, with
#: either sign (docs/fitting.md, "The Python API, the loss and the uncertainty"); reported with
#: --weak, not part of the acceptance.
WEAK_TRUTH = """# Small corners under a wide lobe: c is weakly identified.
c_mm: 0.38
angles:
  - {observation_angle_deg: 0, a: 1150, mu: 0.78}
  - {observation_angle_deg: 10, a: 1120, mu: 0.77}
  - {observation_angle_deg: 20, a: 1050, mu: 0.74}
  - {observation_angle_deg: 30, a: 960, mu: 0.70}
  - {observation_angle_deg: 40, a: 860, mu: 0.64}
"""
TOL = {"a_rel": 0.03, "c_rel": 0.05, "mu_abs": 0.01}
MTF_CHOICES = ("surrogate", "exact")
MODEL_CHOICES = ("rendered", "analytic", "auto")


@dataclass
class DefaultFitSettings:
    """Which fits run (the bundled dataset always; ``synth``/``weak`` add fresh ones) and how."""

    synth: bool = False  #: also fit a fresh airr-synth dataset (other truth)
    mtf: str = "surrogate"  #: airr-fit's mtf= (surrogate or exact)
    model: str = "rendered"  #: airr-fit's model= (rendered, analytic or auto)
    weak: bool = False  #: with synth=true: also the weakly identified truth
    record: str | None = None  #: write the figures to this JSON file
    fit_overrides: list[str] = field(default_factory=list)  #: extra airr-fit overrides (key=value each)


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(PACKAGE_PARENT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _children_cpu_s() -> float:
    """CPU seconds (user + system, every thread) of this process's finished children."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def fit(root: pathlib.Path | None, out: pathlib.Path, extra: list[str]) -> tuple[float, dict]:
    """Runs airr-fit; returns its wall time and results.json, with the child's CPU seconds
    (every thread; on a quiet machine the wall time cannot exceed them) as ``cpu_s``."""
    args = [sys.executable, "-m", "airr.fit", f"hydra.run.dir={out}", "resume=false", "progress=false", *extra]
    if root is not None:
        args.append(f"data.root={root}")
    cpu0 = _children_cpu_s()
    t0 = time.perf_counter()
    proc = subprocess.run(args, cwd=out.parent, env=_env(), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        msg = f"airr-fit failed ({proc.returncode}): {proc.stderr.strip().splitlines()[-1:]}"
        if proc.returncode == 2:  # airr-fit refused its input: bad input here too (exit status 2)
            raise ValueError(msg)
        raise SystemExit(f"{PROG}: {msg}")
    res = json.loads((out / "results.json").read_text())
    res["cpu_s"] = _children_cpu_s() - cpu0
    return wall, res


def intervals(res: dict) -> dict:
    """The uncertainty results.json reports (to compare two runs against their widths)."""
    return {
        "c_mm_interval": res.get("c_mm_interval"), "c_mm_stderr": res.get("c_mm_stderr"), "c_mm_crb": res.get("c_mm_crb"),
        "a_interval": {f"{e['observation_angle_deg']:g}": e.get("a_interval") for e in res["angles"]},
        "mu_interval": {f"{e['observation_angle_deg']:g}": e.get("mu_interval") for e in res["angles"]},
    }


def compare(res: dict, truth: dict) -> dict:
    rows, ok = [], True
    c_err = res["c_mm"] / truth["c_mm"] - 1.0
    ok &= abs(c_err) <= TOL["c_rel"]
    by_angle = {float(t["observation_angle_deg"]): t for t in truth["angles"]}
    for e in res["angles"]:
        t = by_angle[float(e["observation_angle_deg"])]
        a_err = e["a"] / t["a"] - 1.0
        mu_err = e["mu"] - t["mu"]
        ok &= abs(a_err) <= TOL["a_rel"] and abs(mu_err) <= TOL["mu_abs"]
        rows.append({"observation_angle_deg": e["observation_angle_deg"], "a": e["a"], "a_true": t["a"],
                     "a_rel_err": a_err, "mu": e["mu"], "mu_true": t["mu"], "mu_abs_err": mu_err})
    return {"c_mm": res["c_mm"], "c_true": truth["c_mm"], "c_rel_err": c_err, "angles": rows, "pass": bool(ok)}


def report(name: str, wall: float, cmp: dict, res: dict) -> None:
    print(f"\n== {name}: wall {wall:.1f} s, CPU {res['cpu_s']:.1f} s (fit stages "
          f"{res['timings_s']['total_this_process']:.1f} s in-process), load average {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores")
    print(f"c_mm {cmp['c_mm']:.4f} (truth {cmp['c_true']:.4f}, {100 * cmp['c_rel_err']:+.2f} %)")
    for r in cmp["angles"]:
        print(f"  {r['observation_angle_deg']:5.1f} deg  a {r['a']:8.1f} (truth {r['a_true']:7.1f}, "
              f"{100 * r['a_rel_err']:+.2f} %)   mu {r['mu']:.4f} (truth {r['mu_true']:.3f}, {r['mu_abs_err']:+.4f})")
    print("within tolerance" if cmp["pass"] else "OUT OF TOLERANCE", "(a 3 %, c 5 %, mu 0.01)")
    by_name: dict = {}
    for c in res.get("model", {}).get("captures", []):
        by_name.setdefault(c["name"], []).append(f"{c['observation_angle_deg']:g}/{c['floating_distance_mm']:g}")
    for name, where in by_name.items():
        print(f"  model {name!r} at (deg/mm) {', '.join(where)}")


def _fit_args(s: DefaultFitSettings) -> list[str]:
    """The overrides every airr-fit child gets (beside its run folder and dataset)."""
    return [f"mtf={s.mtf}", f"model={s.model}", *s.fit_overrides]


def check(s: DefaultFitSettings) -> None:
    """Refuses a setting out of its choices (ValueError), before anything runs."""
    if s.mtf not in MTF_CHOICES:
        raise ValueError(f"mtf={s.mtf!r}: must be one of {', '.join(MTF_CHOICES)}")
    if s.model not in MODEL_CHOICES:
        raise ValueError(f"model={s.model!r}: must be one of {', '.join(MODEL_CHOICES)}")


def main(argv: list[str] | None = None) -> int:
    """Runs the fits and prints the figures; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, DefaultFitSettings, _run, argv, check=check, doc=__doc__)


def _run(ns: DefaultFitSettings) -> None:
    # Not airr.fit's bundled_dataset_root: importing airr.fit registers its config groups (mtf,
    # model, ...) in Hydra's ConfigStore, and a later job of a sweep would read mtf=... as one.
    extra = _fit_args(ns)
    figures = {"date": time.strftime("%Y-%m-%dT%H:%M:%S"), "cpu_count": os.cpu_count(), "mtf": ns.mtf,
               "model": ns.model, "overrides": ns.fit_overrides, "runs": {}}
    with tempfile.TemporaryDirectory(prefix="airr_default_fit_") as tmp:
        tmp = pathlib.Path(tmp)
        truth = yaml.safe_load((data_path("synthetic") / "ground_truth.yaml").read_text())
        load0 = os.getloadavg()[0]
        wall, res = fit(None, tmp / "bundled", extra)
        cmp = compare(res, truth)
        report("bundled data/synthetic", wall, cmp, res)
        figures["runs"]["bundled"] = {"wall_s": wall, "cpu_s": res["cpu_s"], "load_average_before": load0,
                                      "load_average_after": os.getloadavg()[0], "timings_s": res["timings_s"], **intervals(res), **cmp}
        truths = [("fresh_synth", OTHER_TRUTH)] if ns.synth else []
        if ns.synth and ns.weak:
            truths.append(("weak_synth", WEAK_TRUTH))
        for name, text in truths:
            (tmp / f"{name}.yaml").write_text(text)
            t0 = time.perf_counter()
            syn = subprocess.run([sys.executable, "-m", "airr.synth", f"out={tmp / name}",
                                  f"truth_file={tmp / f'{name}.yaml'}", "seed=7"],
                                 cwd=tmp, env=_env(), capture_output=True, text=True)
            if syn.returncode != 0:
                raise SystemExit(f"{PROG}: airr-synth failed: {syn.stderr.strip().splitlines()[-1:]}")
            print(f"\n(airr-synth: {time.perf_counter() - t0:.0f} s)")
            load0 = os.getloadavg()[0]
            wall, res = fit(tmp / name, tmp / f"{name}_fit", extra)
            cmp = compare(res, yaml.safe_load(text))
            report(f"{name.replace('_', ' ')} (fresh airr-synth dataset)", wall, cmp, res)
            figures["runs"][name] = {"wall_s": wall, "cpu_s": res["cpu_s"], "load_average_before": load0,
                                     "load_average_after": os.getloadavg()[0], "timings_s": res["timings_s"], **intervals(res), **cmp}
    if ns.record:
        pathlib.Path(ns.record).write_text(json.dumps(figures, indent=2) + "\n")
        print(f"recorded {ns.record}")


if __name__ == "__main__":
    raise SystemExit(main())
