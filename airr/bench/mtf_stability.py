"""Stability map of the MTF estimators: where each one fails, and that it says so.

    python -m airr.bench.mtf_stability [out=data/benchmarks]

Run from the repository root. Writes ``data/benchmarks/mtf_stability.csv`` and
``data/benchmarks/mtf_stability.png`` (``out``: another folder; relative to the current one).

Baseline edge: 128 x 128, 5 deg, Gaussian sigma 1 px, levels 0.1 / 0.9, noise-free. Each
sweep changes one thing:

* edge angle 0 to 45 deg (noise-free);
* noise std 0 to 5 % of the edge step (5 seeds each);
* contrast 1.2:1 to 20:1 (bright 0.8, noise std 0.005, 5 seeds each);
* ROI size 16 to 256 px (square);
* heavy-tailed PSFs: sinc^2 and exponential next to the Gaussian, widths 0.5 to 4 px.

For each case and estimator (exact :func:`airr.slanted_edge_mtf`, surrogate
:func:`airr.surrogate_mtf` with its own fit): the MTF50 error against the analytic truth,
max |MTF - truth| up to Nyquist, and the status: ``ok``, ``warned`` (with the warnings) or
``raised`` (with the ValueError). "Silent failure" counts cases with an MTF50 error above
5 % and neither a warning nor an error; the heavy-tailed PSFs are reported apart, since
their error is the ESF truncation of a finite ROI (docs/design-notes.md, section 4), the same for any
estimator that sees only the ROI.
"""
from __future__ import annotations

import pathlib
import time
from dataclasses import dataclass

import numpy as np
import torch

from airr.bench.charts import save_figure, write_csv
from airr.bench.command import run_command
from airr.mtf import edge_image, edge_mtf_crossing, edge_mtf_truth, mtf_difference, slanted_edge_mtf, surrogate_mtf

PROG = "python -m airr.bench.mtf_stability"


@dataclass
class MtfStabilitySettings:
    """Where the CSV and the chart go."""

    out: str = "data/benchmarks"  #: folder for mtf_stability.csv and .png


def truth_mtf50(angle: float, width: float, psf: str) -> float:
    return edge_mtf_crossing(angle, width_px=width, psf=psf)


def _cases() -> list[dict]:
    base = dict(size=128, angle=5.0, width=1.0, psf="gaussian", low=0.1, high=0.9, noise=0.0, seeds=1)
    cases = []
    for a in [0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 10.0, 14.04, 18.43, 20.0, 26.57, 30.0, 35.0, 40.0,
              42.0, 44.0, 45.0]:
        cases.append({**base, "sweep": "angle_deg", "value": a, "angle": a})
    for n in [0.0, 0.25, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0]:
        cases.append({**base, "sweep": "noise_pct_of_step", "value": n, "noise": n / 100 * 0.8, "seeds": 5})
    for ratio in [1.2, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0]:
        cases.append({**base, "sweep": "contrast_ratio", "value": ratio, "high": 0.8, "low": 0.8 / ratio,
                      "noise": 0.005, "seeds": 5})
    for s in [16, 20, 24, 32, 48, 64, 96, 128, 192, 256]:
        cases.append({**base, "sweep": "roi_px", "value": s, "size": s})
    for psf in ["gaussian", "sinc2", "exponential"]:
        for wdt in [0.5, 1.0, 2.0, 4.0]:
            cases.append({**base, "sweep": f"psf_{psf}", "value": wdt, "psf": psf, "width": wdt})
    return cases


def _measure(est: str, img: np.ndarray, c: dict, t50: float) -> dict:
    try:
        if est == "exact":
            r = slanted_edge_mtf(img)
            f, m, warns = r.frequencies, r.mtf, r.warnings
            m50 = r.mtf50
        else:
            fine = np.linspace(0.0, 0.5, 1001)
            s = surrogate_mtf(torch.as_tensor(img), frequencies=torch.as_tensor(fine))
            f, m, warns = fine, s.mtf.numpy(), []
            below = np.flatnonzero(m < 0.5)
            if below.size and below[0] > 0:
                k = int(below[0])
                m50 = f[k - 1] + (m[k - 1] - 0.5) * (f[k] - f[k - 1]) / (m[k - 1] - m[k])
            else:
                m50 = float("nan")
            # the surrogate has no warnings of its own: it shares the exact fit's, so report those
            warns = slanted_edge_mtf(img).warnings
    except ValueError as e:
        return dict(status="raised", mtf50_err_pct=float("nan"), max_err=float("nan"), message=str(e))
    err = mtf_difference((f, m), (f, edge_mtf_truth(f, c["angle"], width_px=c["width"], psf=c["psf"])), f_max=0.5)
    return dict(status="warned" if warns else "ok", mtf50_err_pct=100 * (m50 / t50 - 1), max_err=err,
                message=" | ".join(warns))


def main(argv: list[str] | None = None) -> int:
    """Measures and writes; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``.
    Exit status 0 when no failure was silent, 1 when one was."""
    return run_command(PROG, MtfStabilitySettings, _run, argv, doc=__doc__)


def _run(args: MtfStabilitySettings) -> int:
    out = pathlib.Path(args.out)  # (the writers make it)
    rng = np.random.default_rng(12233)
    rows = []
    t0 = time.time()
    for c in _cases():
        t50 = truth_mtf50(c["angle"], c["width"], c["psf"])
        for seed in range(c["seeds"]):
            img = edge_image((c["size"], c["size"]), c["angle"], width_px=c["width"], psf=c["psf"], low=c["low"],
                             high=c["high"], noise_std=c["noise"], rng=rng)
            for est in ("exact", "surrogate"):
                r = _measure(est, img, c, t50)
                rows.append(dict(sweep=c["sweep"], value=c["value"], estimator=est, seed=seed, **r))
    write_csv(out / "mtf_stability.csv", rows, digits=5, nan="nan")
    print(f"mtf_stability: {len(rows)} measurements in {time.time() - t0:.0f} s")
    silent = []
    for sweep in dict.fromkeys(r["sweep"] for r in rows):
        print(f"  {sweep}:")
        for est in ("exact", "surrogate"):
            parts = []
            for v in dict.fromkeys(r["value"] for r in rows if r["sweep"] == sweep):
                sel = [r for r in rows if r["sweep"] == sweep and r["value"] == v and r["estimator"] == est]
                st = sel[0]["status"] if len({r["status"] for r in sel}) == 1 else "mixed"
                e = np.nanmedian(np.abs([r["mtf50_err_pct"] for r in sel])) if st != "raised" else float("nan")
                parts.append(f"{v:g}:{'raise' if st == 'raised' else f'{e:.2f}%'}{'*' if st in ('warned', 'mixed') else ''}")
                for r in sel:
                    if r["status"] == "ok" and abs(r["mtf50_err_pct"]) > 5 and not sweep.startswith("psf_"):
                        silent.append((sweep, v, est, r["mtf50_err_pct"]))
            print(f"    {est:9s} |MTF50 err| median  " + "  ".join(parts))
            if sweep.startswith("psf_"):
                mx = [np.nanmedian([r["max_err"] for r in rows if r["sweep"] == sweep and r["value"] == v
                                    and r["estimator"] == est])
                      for v in dict.fromkeys(r["value"] for r in rows if r["sweep"] == sweep)]
                print(f"    {est:9s} max|MTF-truth| to Nyquist  " + "  ".join(f"{m:.4f}" for m in mx))
    print("  (* = warned in at least one seed; raise = ValueError)")
    print(f"  silent failures (|MTF50 err| > 5 % with no warning or error, PSF sweeps apart): {len(silent)}")
    for s in silent[:10]:
        print(f"    {s}")
    _chart(rows, out / "mtf_stability.png")
    print(f"  wrote {out / 'mtf_stability.csv'} and {out / 'mtf_stability.png'}")
    return 0 if not silent else 1


def _chart(rows: list[dict], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    sweeps = ["angle_deg", "noise_pct_of_step", "contrast_ratio", "roi_px", "psf"]
    metrics = [("mtf50_err_pct", "|MTF50 error| (%)", (1e-4, 60), 30.0),
               ("max_err", "max |MTF - truth| to Nyquist", (1e-6, 0.6), 0.3)]
    fig, axes = plt.subplots(2, len(sweeps), figsize=(17, 6.4))
    for row, (key, ylabel, ylim, ymark) in enumerate(metrics):
        for ax, sweep in zip(axes[row], sweeps):
            groups = [f"psf_{k}" for k in ("gaussian", "sinc2", "exponential")] if sweep == "psf" else [sweep]
            for g, colour in zip(groups, ("C0", "C1", "C2")):
                for est, mk, dx in (("exact", "o", 1.0), ("surrogate", "x", 1.03)):
                    xs, ys, warned, raised = [], [], [], []
                    for v in dict.fromkeys(r["value"] for r in rows if r["sweep"] == g):
                        sel = [r for r in rows if r["sweep"] == g and r["value"] == v and r["estimator"] == est]
                        if all(r["status"] == "raised" for r in sel):
                            raised.append(v)
                            continue
                        xs.append(v * (dx if sweep != "angle_deg" else 1.0))
                        ys.append(max(float(np.nanmedian(np.abs([r[key] for r in sel]))), ylim[0]))
                        warned.append(any(r["status"] == "warned" for r in sel))
                    c = colour if sweep == "psf" else ("C0" if est == "exact" else "C3")
                    lab = est + (f" {g[4:]}" if sweep == "psf" else "")
                    ax.plot(xs, ys, "-", color=c, lw=0.8, alpha=0.5)
                    ax.scatter([x for x, w in zip(xs, warned) if not w], [y for y, w in zip(ys, warned) if not w],
                               marker=mk, color=c, s=16, label=lab)
                    if mk == "o":
                        ax.scatter([x for x, w in zip(xs, warned) if w], [y for y, w in zip(ys, warned) if w],
                                   marker="o", facecolors="none", edgecolors=c, s=50)
                    else:
                        ax.scatter([x for x, w in zip(xs, warned) if w], [y for y, w in zip(ys, warned) if w],
                                   marker="x", color=c, s=50)
                    if raised:
                        ax.scatter(raised, [ymark] * len(raised), marker="v", color="k", s=20,
                                   label="ValueError" if est == "exact" else None)
            ax.set_yscale("log")
            ax.set_ylim(*ylim)
            if sweep in ("contrast_ratio", "roi_px", "psf"):
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
                ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
            ax.set(xlabel={"psf": "PSF width (px)"}.get(sweep, sweep), title=sweep if row == 0 else None)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.legend(fontsize=6)
        axes[row][0].set_ylabel(ylabel + "\nlarge marker = warned")
    fig.tight_layout()
    save_figure(fig, path, dpi=60)


if __name__ == "__main__":
    raise SystemExit(main())
