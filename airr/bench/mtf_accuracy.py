"""Accuracy of the MTF estimators against analytic truth.

    python -m airr.bench.mtf_accuracy [out=data/benchmarks] [noisy_seeds=2]

Run from the repository root. Writes ``data/benchmarks/mtf_accuracy.csv`` (one row per edge and
estimator) and ``data/benchmarks/mtf_accuracy.png`` (``out``: another folder; relative to the
current one), and prints the figures against the targets.

Edges: 128 x 128, Gaussian blur sigma 0.5 to 4 px, angles 2 to 30 degrees (26.57 = atan 1/2
left out), vertical and horizontal, exact pixel integrals (:func:`airr.mtf.edge_image`).
Truth: exp(-2 pi^2 sigma^2 f^2) sinc(f cos phi) sinc(f sin phi) (docs/design-notes.md, section 5).
Noise-free levels 0.1 / 0.9; noisy: levels 0.15 / 0.75 with additive noise of std 0.01.
For scale, the noise-free edges are also measured with ``window="hann"`` (the classic
edge-centred Hann window of public implementations); it is not held to the targets.

Surrogate against exact (columns ``vs_exact_before`` / ``vs_exact_after`` of the surrogate
rows: max |MTF_surrogate - MTF_exact| up to Nyquist on the exact's grid): "before" is the
surrogate on the exact fit's geometry (its default path until it had its own fit), "after"
the surrogate with its own torch fit (the default now).
"""
from __future__ import annotations

import pathlib
import time
from dataclasses import dataclass

import numpy as np
import torch

from airr.bench.charts import save_figure, write_csv
from airr._validate import number
from airr.bench.command import run_command
from airr.mtf import edge_image, edge_mtf_crossing, edge_mtf_truth, mtf_difference, slanted_edge_mtf, surrogate_mtf

PROG = "python -m airr.bench.mtf_accuracy"

ANGLES = [2.0, 3.5, 5.0, 6.5, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0, 28.0, 30.0]
SIGMAS = [0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0]
ORIENTATIONS = ["vertical", "horizontal"]
TARGETS = {"max_err_median": 0.005, "max_err_worst": 0.01, "mtf50_median_pct": 0.25, "noisy_mtf50_median_pct": 1.0}


@dataclass
class MtfAccuracySettings:
    """Where the CSV and the chart go, and how many noise realisations each noisy edge gets."""

    out: str = "data/benchmarks"  #: folder for mtf_accuracy.csv and .png
    noisy_seeds: int = 2  #: noise realisations per noisy edge


def truth_mtf50(angle: float, sigma: float) -> float:
    return edge_mtf_crossing(angle, width_px=sigma)


def versus_exact(img: np.ndarray) -> tuple[float, float]:
    """max |surrogate - exact| up to Nyquist: (on the exact's geometry, with the surrogate's own fit)."""
    r = slanted_edge_mtf(img)
    nyq = r.frequencies <= 0.5 + 1e-12
    f = torch.as_tensor(r.frequencies[nyq])
    before = surrogate_mtf(torch.as_tensor(img), frequencies=f, geometry=r).mtf.numpy()
    after = surrogate_mtf(torch.as_tensor(img), frequencies=f).mtf.numpy()
    return float(np.abs(before - r.mtf[nyq]).max()), float(np.abs(after - r.mtf[nyq]).max())


def measure(img: np.ndarray, angle: float, sigma: float, estimator: str) -> tuple[float, float]:
    """(max |MTF - truth| up to Nyquist, MTF50 relative error) of one estimator."""
    if estimator in ("exact", "exact-hann"):
        r = slanted_edge_mtf(img, window="hann" if estimator == "exact-hann" else "auto")
        f, m, m50 = r.frequencies, r.mtf, r.mtf50
    else:
        f = slanted_edge_mtf(img).frequencies  # the same grid, then the surrogate with its own fit
        f = f[f <= 0.5 + 1e-12]
        s = surrogate_mtf(torch.as_tensor(img), frequencies=torch.as_tensor(f))
        m = s.mtf.numpy()
        # MTF50 of the surrogate curve: linear interpolation on a fine grid around the crossing
        fine = np.linspace(0.0, 0.5, 2001)
        mf = surrogate_mtf(torch.as_tensor(img), frequencies=torch.as_tensor(fine), geometry=s.geometry).mtf.numpy()
        k = int(np.argmax(mf < 0.5))
        m50 = fine[k - 1] + (mf[k - 1] - 0.5) * (fine[k] - fine[k - 1]) / (mf[k - 1] - mf[k])
    err = mtf_difference((f, m), (f, edge_mtf_truth(f, angle, width_px=sigma)), f_max=0.5)
    return err, float(m50 / truth_mtf50(angle, sigma) - 1.0)


def main(argv: list[str] | None = None) -> int:
    """Measures and writes; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``.
    Exit status 0 when the targets were met, 1 when not."""
    return run_command(PROG, MtfAccuracySettings, _run, argv, check=_check, doc=__doc__)


def _check(s: MtfAccuracySettings) -> None:
    """Refuses a ``noisy_seeds`` below 1 (the noisy figures need at least one realisation)."""
    number("noisy_seeds", s.noisy_seeds, ge=1, integer=True)


def _run(args: MtfAccuracySettings) -> int:
    out = pathlib.Path(args.out)  # (the writers make it)
    rng = np.random.default_rng(2026)
    rows = []
    t0 = time.time()
    for angle in ANGLES:
        for sigma in SIGMAS:
            for orient in ORIENTATIONS:
                clean = edge_image((128, 128), angle, width_px=sigma, orientation=orient, low=0.1, high=0.9)
                vs = versus_exact(clean)
                for est in ("exact", "surrogate", "exact-hann"):
                    err, e50 = measure(clean, angle, sigma, est)
                    rows.append(dict(case="noise-free", estimator=est, angle_deg=angle, sigma_px=sigma,
                                     orientation=orient, seed=-1, max_err=err, mtf50_err=e50,
                                     vs_exact_before=vs[0] if est == "surrogate" else "",
                                     vs_exact_after=vs[1] if est == "surrogate" else ""))
                for seed in range(args.noisy_seeds):
                    noisy = edge_image((128, 128), angle, width_px=sigma, orientation=orient, low=0.15, high=0.75,
                                       noise_std=0.01, rng=rng)
                    vs = versus_exact(noisy)
                    for est in ("exact", "surrogate"):
                        err, e50 = measure(noisy, angle, sigma, est)
                        rows.append(dict(case="noise 0.01", estimator=est, angle_deg=angle, sigma_px=sigma,
                                         orientation=orient, seed=seed, max_err=err, mtf50_err=e50,
                                         vs_exact_before=vs[0] if est == "surrogate" else "",
                                         vs_exact_after=vs[1] if est == "surrogate" else ""))
    write_csv(out / "mtf_accuracy.csv", rows, nan="nan")

    print(f"mtf_accuracy: {len(rows)} measurements in {time.time() - t0:.0f} s")
    ok = True
    summary = {}
    for est in ("exact", "surrogate"):
        clean = [r for r in rows if r["case"] == "noise-free" and r["estimator"] == est]
        noisy = [r for r in rows if r["case"] == "noise 0.01" and r["estimator"] == est]
        me = np.array([r["max_err"] for r in clean])
        e50 = np.abs([r["mtf50_err"] for r in clean]) * 100
        n50 = np.abs([r["mtf50_err"] for r in noisy]) * 100
        figs = {"max_err_median": float(np.median(me)), "max_err_worst": float(me.max()),
                "mtf50_median_pct": float(np.median(e50)), "noisy_mtf50_median_pct": float(np.median(n50))}
        summary[est] = (figs, e50, n50, me)
        print(f"  {est:9s} noise-free ({len(clean)} edges): max|MTF-truth| to Nyquist median {figs['max_err_median']:.2e} "
              f"(target {TARGETS['max_err_median']}), worst {figs['max_err_worst']:.2e} (target {TARGETS['max_err_worst']}); "
              f"|MTF50 err| median {figs['mtf50_median_pct']:.3f} % (target {TARGETS['mtf50_median_pct']} %), "
              f"max {e50.max():.3f} %")
        print(f"  {est:9s} noise 0.01 ({len(noisy)} edges): |MTF50 err| median {figs['noisy_mtf50_median_pct']:.3f} % "
              f"(target {TARGETS['noisy_mtf50_median_pct']} %), 95th pct {np.percentile(n50, 95):.3f} %, max {n50.max():.3f} %")
        ok &= all(figs[k] <= TARGETS[k] for k in TARGETS)
    for case in ("noise-free", "noise 0.01"):
        sur = [r for r in rows if r["case"] == case and r["estimator"] == "surrogate"]
        b = np.array([r["vs_exact_before"] for r in sur])
        a = np.array([r["vs_exact_after"] for r in sur])
        print(f"  surrogate vs exact, {case} ({len(sur)} edges), max|MTF_sur - MTF_exact| to Nyquist: "
              f"before (exact's geometry) max {b.max():.2e} mean {b.mean():.2e}; "
              f"after (own torch fit) max {a.max():.2e} mean {a.mean():.2e}")
    hann = [r for r in rows if r["estimator"] == "exact-hann"]
    print(f"  for scale, the same estimator with the classic edge-centred Hann window (window='hann'): "
          f"max|MTF-truth| median {np.median([r['max_err'] for r in hann]):.4f}, "
          f"|MTF50 err| median {100 * np.median(np.abs([r['mtf50_err'] for r in hann])):.2f} %")
    _chart(rows, out / "mtf_accuracy.png")
    print(f"  targets met: {ok}; wrote {out / 'mtf_accuracy.csv'} and {out / 'mtf_accuracy.png'}")
    return 0 if ok else 1


def _chart(rows: list[dict], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for est, mk in (("exact", "o"), ("surrogate", "x")):
        clean = [r for r in rows if r["case"] == "noise-free" and r["estimator"] == est]
        axes[0].semilogy([r["sigma_px"] + (0.04 if est == "surrogate" else 0) for r in clean],
                         [max(r["max_err"], 1e-7) for r in clean], mk, ms=3, alpha=0.6, label=est)
        noisy = [r for r in rows if r["case"] == "noise 0.01" and r["estimator"] == est]
        axes[1].plot([r["angle_deg"] + (0.3 if est == "surrogate" else 0) for r in noisy],
                     [100 * r["mtf50_err"] for r in noisy], mk, ms=3, alpha=0.6, label=est)
    axes[0].axhline(0.005, color="k", ls="--", lw=0.8, label="median target")
    axes[0].axhline(0.01, color="r", ls="--", lw=0.8, label="worst target")
    axes[0].set(xlabel="Gaussian sigma (px)", ylabel="max |MTF - truth| to Nyquist",
                title="noise-free 128x128 edges, 2-30 deg")
    axes[1].axhspan(-1, 1, color="g", alpha=0.1, label="±1 % (median target)")
    axes[1].set(xlabel="edge angle (deg)", ylabel="MTF50 error (%)", title="noise std 0.01, levels 0.15/0.75")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=80)


if __name__ == "__main__":
    raise SystemExit(main())
