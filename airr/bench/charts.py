"""Benchmark tables and charts: CSV in and out, the Pareto front, time-against-error charts.

* :func:`write_csv` / :func:`read_csv`: rows of dicts with a fixed column order (or the first
  row's keys), floats to 6 significant digits; NaN is written as an empty cell (and read back
  as NaN). Every benchmark's CSV goes through :func:`write_csv`.
* :func:`save_figure`: a chart written as a PNG (folders made) and closed.
* :func:`pareto_front`: the points no other point beats in both time and error.
* :func:`plot_time_vs_error`: one panel per scene, wall time against MTF error on log axes,
  the Pareto front drawn and its points labelled.
* :func:`plot_stability`: the 1-D stability study of Eq. 6 (:mod:`airr.bench.stability`);
* :func:`plot_fit_stability`: the stability of the fit itself (:mod:`airr.bench.fit_stability`).

Matplotlib is imported inside the plotting functions with the non-interactive Agg backend.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "pareto_front",
    "plot_fit_stability",
    "plot_stability",
    "plot_time_vs_error",
    "read_csv",
    "save_figure",
    "write_csv",
]


def _cell(v: Any, digits: int, nan: str) -> str:
    if isinstance(v, float):
        return nan if math.isnan(v) else f"{v:.{digits}g}"
    return str(v)


def write_csv(
    path: str | Path,
    rows: Iterable[dict],
    columns: Sequence[str] | None = None,
    *,
    digits: int = 6,
    nan: str = "",
) -> Path:
    """Writes ``rows`` (dicts) as a CSV, its folder made; returns the path.

    Args:
        path: the file.
        rows: one dict a row; a key missing from a row is an empty cell.
        columns: the header, in order; ``None``: the first row's keys.
        digits: significant digits of a float.
        nan: what a NaN float is written as (``""``, which :func:`read_csv` reads back as NaN;
            some benchmark files keep ``"nan"``).
    """
    path = Path(path)
    rows = list(rows)
    cols = list(rows[0]) if columns is None and rows else list(columns or [])
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(c, ""), digits, nan) for c in cols])
    return path


def _parse(v: str):
    if v == "":
        return math.nan
    if v in ("True", "False"):
        return v == "True"
    try:
        x = float(v)
    except ValueError:
        return v
    return int(x) if x.is_integer() and "." not in v and "e" not in v.lower() else x


def read_csv(path: str | Path) -> list[dict]:
    """Rows of a CSV written by :func:`write_csv` (numbers, booleans and NaN parsed back)."""
    with open(path, newline="") as fh:
        return [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def save_figure(fig: Any, path: str | Path, *, dpi: int = 110) -> Path:
    """Writes ``fig`` as a PNG at ``dpi`` (folders made), closes it and returns the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the Pareto-optimal points (minimise both coordinates), by increasing x.

    A point is on the front when no other point is at most as large in both coordinates and
    smaller in one. NaN points are never on it.
    """
    idx = [i for i, (x, y) in enumerate(points) if not (math.isnan(x) or math.isnan(y))]
    idx.sort(key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in idx:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _style(row: dict) -> tuple[str, str]:
    """(colour, marker) of a row: colour by model variant, marker by MTF method."""
    if row["kind"] == "analytic":
        colour = "black"
    elif row.get("stray_paths") is True:
        colour = "tab:purple"
    elif row.get("effective_area") is False:
        colour = "tab:orange"
    elif row.get("angle_dependent_shift") is False:
        colour = "tab:green"
    elif float(row.get("k_lobes", 10)) < 10:
        colour = "tab:red"
    else:
        colour = "tab:blue"
    return colour, ("o" if row["mtf_method"] == "exact" else "^")


_LEGEND = (
    ("tab:blue", "rendered, all terms (K=10)"),
    ("tab:green", "normal-incidence shift tables"),
    ("tab:orange", "no effective-area weight"),
    ("tab:red", "lower lobe truncation K"),
    ("tab:purple", "+ stray paths"),
    ("black", "analytic (0 deg only)"),
)


def plot_time_vs_error(rows: Sequence[dict], path: str | Path, *, title: str = "", time_key: str = "wall_time_s",
                       error_key: str = "mtf_error") -> Path:
    """Time against MTF error (log-log), one panel per scene, the Pareto front marked.

    Each point is one (setting, resolution, estimator); the front (per scene) is drawn as a
    step line and its points are labelled with the setting's name, resolution and estimator.
    The reference's noise floor (its largest value in the panel) is a dotted line: errors
    below it are not resolved.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.ticker import NullFormatter

    scenes = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(scenes), figsize=(6.5 * len(scenes), 5.2), squeeze=False)
    for ax, name in zip(axes[0], scenes):
        sub = [r for r in rows if r["scene"] == name]
        pts = [(float(r[time_key]), max(float(r[error_key]), 1e-5)) for r in sub]
        for r, (x, y) in zip(sub, pts):
            colour, marker = _style(r)
            size = 14 + 10 * math.log2(max(int(r["resolution"]) // 32, 1))
            ax.scatter(x, y, s=size, c=colour, marker=marker, alpha=0.75, edgecolors="none")
        front = pareto_front(pts)
        fx = [pts[i][0] for i in front]
        fy = [pts[i][1] for i in front]
        if front:
            ax.step(fx, fy, where="post", color="0.3", lw=1.2, zorder=0)
            ax.scatter(fx, fy, s=90, facecolors="none", edgecolors="k", lw=1.2, label="Pareto front")
            labels: dict[str, list] = {}
            for i in front:  # one label per setting: its exact and surrogate points nearly coincide
                r = sub[i]
                head = f"{r['setting']} {int(r['resolution'])}px"
                labels.setdefault(head, [pts[i], []])[1].append(r["mtf_method"])
            for k, (head, ((x, y), methods)) in enumerate(labels.items()):
                ax.annotate(f"{head} ({'+'.join(dict.fromkeys(methods))})", (x, y), fontsize=6.5,
                            xytext=(6, 5 if k % 2 == 0 else -12), textcoords="offset points")
        floor = max((float(r["ref_noise_floor"]) for r in sub), default=math.nan)
        if not math.isnan(floor):
            ax.axhline(floor, color="0.5", ls=":", lw=1)
            ax.text(ax.get_xlim()[0], floor, " reference noise floor", va="bottom", fontsize=7, color="0.4")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        s0 = sub[0]
        ax.set_title(f"{name}: {s0['observation_angle_deg']:g} deg, L = {s0['floating_distance_mm']:g} mm, "
                     f"a = {s0['a']:g}, c = {s0['c_mm']:g} mm", fontsize=9)
        ax.set_xlabel(f"{time_key} (s, primal render + MTF)")
        ax.set_ylabel("MTF error: max |MTF - MTF_ref|, f <= 1 lp/mm")
        ax.grid(True, which="both", alpha=0.25)
    handles = [Line2D([], [], marker="s", ls="", color=c, label=t) for c, t in _LEGEND]
    handles += [Line2D([], [], marker="o", ls="", color="0.4", label="exact MTF"),
                Line2D([], [], marker="^", ls="", color="0.4", label="surrogate MTF"),
                Line2D([], [], marker="o", ls="-", mfc="none", color="k", label="Pareto front (size: resolution)")]
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8, frameon=False)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.09, 1, 0.97))
    return save_figure(fig, path)


def plot_stability(init_rows: Sequence[dict], c_rows: Sequence[dict], path: str | Path, *, title: str = "") -> Path:
    """Three panels: success rate of the 1-D recovery of a against the initial guess's distance
    (one line per spp and noise level), the same fits' error of a against spp, and the
    relative error of c's estimate against c / diffraction blur (log-log, median and range
    over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.ticker import NullFormatter

    fig, (ax1, ax3, ax2) = plt.subplots(1, 3, figsize=(18, 5))
    keys = list(dict.fromkeys((r["spp"], r["noise_std"]) for r in init_rows))
    cmap = plt.get_cmap("viridis")
    for j, (spp, noise) in enumerate(keys):
        sub = [r for r in init_rows if r["spp"] == spp and r["noise_std"] == noise]
        ratios = sorted(set(float(r["init_ratio"]) for r in sub))
        rate = [np.mean([bool(r["success"]) for r in sub if float(r["init_ratio"]) == q]) for q in ratios]
        ax1.plot(ratios, rate, marker="o", color=cmap(j / max(len(keys) - 1, 1)), label=f"{spp} spp, noise {noise:g}")
    ax1.set_xscale("log")
    all_ratios = sorted(set(float(r["init_ratio"]) for r in init_rows))
    ax1.set_xticks(all_ratios, [f"{q:g}" for q in all_ratios], fontsize=7)
    ax1.xaxis.set_minor_formatter(NullFormatter())
    ax1.axvline(1.0, color="0.6", lw=0.8)
    ax1.set_xlabel("initial guess a0 / a_true (log)")
    ax1.set_ylabel("success rate (|a_hat / a_true - 1| < tolerance)")
    ax1.set_ylim(-0.05, 1.05)
    ax1.set_title("recovery of a from an initial guess (1-D Eq. 6, Nelder-Mead);\n"
                  "lines of equal rate overlap", fontsize=9)
    ax1.grid(True, which="both", alpha=0.25)
    ax1.legend(fontsize=7)
    # the same fits: |a_hat / a - 1| against spp (the start does not matter where the rate is flat)
    spps = sorted(set(int(r["spp"]) for r in init_rows))
    for j, noise in enumerate(dict.fromkeys(float(r["noise_std"]) for r in init_rows)):
        med, lo, hi = [], [], []
        for spp in spps:
            e = [abs(float(r["rel_error"])) for r in init_rows if int(r["spp"]) == spp and float(r["noise_std"]) == noise]
            med.append(max(np.median(e), 1e-5))
            lo.append(max(min(e), 1e-5))
            hi.append(max(max(e), 1e-5))
        colour = plt.get_cmap("plasma")(j / 3)
        ax3.plot(spps, med, marker="o", color=colour, label=f"noise {noise:g} (median; band: range)")
        ax3.fill_between(spps, lo, hi, color=colour, alpha=0.12)
    ax3.set_xscale("log")
    ax3.set_yscale("log")
    ax3.set_xticks(spps, [str(v) for v in spps])
    ax3.xaxis.set_minor_formatter(NullFormatter())
    ax3.set_xlabel("capture spp (log)")
    ax3.set_ylabel("|a_hat / a_true - 1| over seeds and starts")
    ax3.set_title("error of a against the capture's samples per pixel", fontsize=9)
    ax3.grid(True, which="both", alpha=0.25)
    ax3.legend(fontsize=7)
    noises = list(dict.fromkeys(float(r["noise_std"]) for r in c_rows))
    for j, noise in enumerate(noises):
        sub = [r for r in c_rows if float(r["noise_std"]) == noise]
        ratios = sorted(set(float(r["c_over_blur"]) for r in sub))
        errs = [[abs(float(r["rel_error"])) for r in sub if float(r["c_over_blur"]) == q] for q in ratios]
        med = [max(np.median(e), 1e-5) for e in errs]
        lo = [max(min(e), 1e-5) for e in errs]
        hi = [max(max(e), 1e-5) for e in errs]
        colour = plt.get_cmap("plasma")(j / max(len(noises) - 1, 1) * 0.8)
        ax2.plot(ratios, med, marker="o", color=colour, label=f"noise {noise:g} (median over seeds)")
        ax2.fill_between(ratios, lo, hi, color=colour, alpha=0.15)
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.xaxis.set_minor_formatter(NullFormatter())
    ax2.set_xlabel("c / diffraction blur (c a / (pi R))")
    ax2.set_ylabel("|c_hat / c_true - 1|")
    ax2.set_title("estimate of c at 0 deg, a known (1-D Eq. 6, bounded search)", fontsize=9)
    ax2.grid(True, which="both", alpha=0.25)
    ax2.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return save_figure(fig, path)


def _normalised_error(r: dict) -> float:
    """The worst of |a_rel| / 0.03, |c_rel| / 0.05, |mu_abs| / 0.01 (<= 1: success); inf for a failed fit."""
    from airr.bench.fitting import TOLERANCES

    vals = [r.get(k) for k in ("a_rel", "c_rel", "mu_abs")]
    if any(_missing(v) for v in vals):
        return math.inf
    return max(abs(float(v)) / TOLERANCES[k] for v, k in zip(vals, ("a_rel", "c_rel", "mu_abs")))


def plot_fit_stability(rows: Sequence[dict], path: str | Path, *, title: str = "") -> Path:
    """Four panels of the fit-level stability study (:mod:`airr.bench.fit_stability`).

    (a) success rate against the start a0 / a (log x; one line per direction of c0),
    (b) against the fit's spp, (c) against the captures' relative noise at the bright level:
    each with the median over seeds of the worst error / tolerance on a right-hand log axis
    (dashed; 1 is the tolerance); (d) |c_hat / c - 1| against c / diffraction blur (log-log,
    median and range over seeds, the 5 % tolerance dotted), each point labelled with its
    success rate. Rates are over the seeds of a cell (n on the x labels' panel title).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.ticker import NullFormatter

    from airr.bench.fitting import TOLERANCES

    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))
    colours = {"same": "tab:blue", "opposite": "tab:red", "default": "tab:blue", "truth": "k"}

    def cell_stats(sub: list[dict], key: str) -> tuple[list[float], list[float], list[float], list[int]]:
        xs = sorted(set(float(r[key]) for r in sub))
        rate, med, n = [], [], []
        for x in xs:
            c = [r for r in sub if float(r[key]) == x]
            rate.append(float(np.mean([bool(r["success"]) for r in c])))
            med.append(float(np.median([min(_normalised_error(r), 1e3) for r in c])))
            n.append(len(c))
        return xs, rate, med, n

    def rate_panel(ax, study: str, key: str, xlabel: str, heading: str, groups: list[str]) -> None:
        sub = [r for r in rows if r["study"] == study]
        if not sub:
            ax.set_axis_off()
            ax.set_title(f"{heading}: not run", fontsize=9)
            return
        ax2 = ax.twinx()
        ns = set()
        for g in groups:
            part = [r for r in sub if r["init_direction"] in (g, "truth")] if study == "init" else sub
            if not part:
                continue
            xs, rate, med, n = cell_stats(part, key)
            ns.update(n)
            label = {"same": "c0 / c = a0 / a", "opposite": "c0 / c = a / a0"}.get(g, "success rate")
            ax.plot(xs, rate, marker="o", color=colours.get(g, "tab:blue"), label=label)
            ax2.plot(xs, med, ls="--", marker=".", color=colours.get(g, "tab:blue"), alpha=0.6)
        ax2.axhline(1.0, color="0.5", ls=":", lw=1)
        ax2.set_yscale("log")
        lo2, hi2 = ax2.get_ylim()
        ax2.set_ylim(min(lo2, 0.1), max(hi2, 10.0))
        ax2.set_ylabel("median worst error / tolerance (dashed)", fontsize=8)
        xs_all = sorted(set(float(r[key]) for r in sub))
        ax.set_xscale("log")
        ax.set_xticks(xs_all, [f"{x:.3g}" for x in xs_all], fontsize=7)
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("success rate (a 3 %, c 5 %, mu 0.01)")
        ax.set_title(f"{heading} (n = {'/'.join(str(v) for v in sorted(ns))} per point)", fontsize=9)
        ax.grid(True, which="both", alpha=0.25)
        if study == "init":
            ax.axvline(1.0, color="0.6", lw=0.8)
            ax.legend(fontsize=7, loc="lower left")

    rate_panel(axes[0, 0], "init", "x", "start a0 / a_true (log)", "(a) success against the initial guess",
               ["same", "opposite"])
    rate_panel(axes[0, 1], "spp", "spp", "fit render spp (render.spp; 1024-spp control variate kept)",
               "(b) success against the fit's samples per pixel", ["default"])
    rate_panel(axes[1, 0], "noise", "noise_rel", "captures' relative noise at the bright level (log)",
               "(c) success against measurement noise", ["default"])
    ax = axes[1, 1]
    sub = [r for r in rows if r["study"] == "c"]
    if sub:
        xs = sorted(set(float(r["c_over_blur"]) for r in sub))
        errs = [[abs(float(r["c_rel"])) if not _missing(r.get("c_rel")) else 1.0 for r in sub
                 if float(r["c_over_blur"]) == x] for x in xs]
        rates = [float(np.mean([bool(r["success"]) for r in sub if float(r["c_over_blur"]) == x])) for x in xs]
        med = [max(float(np.median(e)), 1e-4) for e in errs]
        ax.plot(xs, med, marker="o", color="tab:purple", label="|c_hat / c - 1|, median over seeds (band: range)")
        ax.fill_between(xs, [max(min(e), 1e-4) for e in errs], [max(max(e), 1e-4) for e in errs],
                        color="tab:purple", alpha=0.15)
        for x, m, q in zip(xs, med, rates):
            ax.annotate(f"{100 * q:.0f}% ok", (x, m), xytext=(4, 6), textcoords="offset points", fontsize=7)
        ax.axhline(TOLERANCES["c_rel"], color="0.4", ls=":", lw=1, label="tolerance 5 %")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(xs, [f"{x:.2g}" for x in xs], fontsize=7)
        ax.xaxis.set_minor_formatter(NullFormatter())
        lo, hi = ax.get_ylim()
        ax.set_ylim(min(lo, 1e-3), max(hi, 1.0))
        ax.set_xlabel("c / diffraction blur (c a / (pi R), R = d_rr + shortest L)")
        ax.set_ylabel("|c_hat / c_true - 1|")
        ax.set_title("(d) the estimate of c as c shrinks under the diffraction blur", fontsize=9)
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(fontsize=7)
    else:
        ax.set_axis_off()
        ax.set_title("(d) c against the diffraction blur: not run", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return save_figure(fig, path)


def _missing(v) -> bool:
    return v is None or v == "" or (isinstance(v, float) and math.isnan(v))
