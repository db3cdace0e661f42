"""Measurements on the real captures: mean MTF against floating distance, the tone curve's
effect, and the two L = 300 mm shots (figures for docs/real-captures.md).

    python -m airr.bench.real_captures dataset=DATASET [photos=DIR] [out=DIR]

``dataset`` (must be given) is a folder airr-ingest wrote (its ingest.json is read): the
bundled data/real/uec-2024-09-06/dataset or one ingested from the full photos; a folder
without ingest.json is refused before anything is written. With ``photos`` (the input
folder, captures.yaml and the files), each photo at 0 deg is decoded three ways (inverse
sRGB, a pure 2.2 power law, and no linearisation) and measured on the same square, to show
how much the tone-curve assumption moves MTF50 and the mean MTF. Run from the repository
root, it writes data/real/uec-2024-09-06/mean_mtf_vs_distance.csv and
docs/figures/real_mean_mtf_vs_distance.png (``out``: another folder to write those two paths
under; relative to the current one).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import MISSING

from airr.bench.command import run_command

PROG = "python -m airr.bench.real_captures"
#: Where the two outputs go, under ``out``.
CSV_PATH = Path("data/real/uec-2024-09-06/mean_mtf_vs_distance.csv")
FIGURE_PATH = Path("docs/figures/real_mean_mtf_vs_distance.png")


def weighted_line(x: np.ndarray, y: np.ndarray, s: np.ndarray) -> dict:
    """Weighted least-squares line y = a + b x with 1/s^2 weights: slope, its standard error
    (from the stated errors and, separately, scaled by sqrt(chi2/dof)), chi2/dof."""
    w = 1 / s**2
    a_mat = np.c_[np.ones_like(x), x]
    cov = np.linalg.inv(a_mat.T @ (a_mat * w[:, None]))
    coef = cov @ (a_mat.T @ (w * y))
    chi2 = float(np.sum(w * (y - a_mat @ coef) ** 2))
    dof = len(x) - 2
    return {"intercept": float(coef[0]), "slope": float(coef[1]), "slope_err": float(math.sqrt(cov[1, 1])),
            "chi2_dof": chi2 / dof, "slope_err_scaled": float(math.sqrt(cov[1, 1] * max(1.0, chi2 / dof))),
            "dof": dof}


@dataclass
class RealCapturesSettings:
    """The ingested ``dataset``, optionally its input ``photos``, and where the outputs go."""

    dataset: str = MISSING  #: a folder airr-ingest wrote (its ingest.json is read)
    photos: str | None = None  #: the ingest input folder: also compare tone curves
    out: str = "."  #: folder the two outputs are written under (default: the current one)


def _check(s: RealCapturesSettings) -> None:
    """Refuses a dataset without ingest.json, or photos that are not a folder, before anything is written."""
    if not (Path(s.dataset) / "ingest.json").is_file():
        raise ValueError(f"dataset={s.dataset!r} has no ingest.json; allowed: a folder airr-ingest wrote")
    if s.photos is not None and not Path(s.photos).is_dir():
        raise ValueError(f"photos={s.photos!r} is not a folder; allowed: the ingest input folder (captures.yaml and the photos)")


def main(argv: list[str] | None = None) -> int:
    """Measures and writes the two outputs; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``."""
    return run_command(PROG, RealCapturesSettings, _run, argv, check=_check, doc=__doc__)


def _run(args: RealCapturesSettings) -> int:
    manifest = Path(args.dataset) / "ingest.json"
    recs = json.loads(manifest.read_text())["images"]
    zero = sorted((r for r in recs if r["observation_angle_deg"] == 0), key=lambda r: (r["floating_distance_mm"], r["file"]))
    rows = []
    print("file, D, n_edges, mean MTF f<=1 +- stderr, f<=0.6 +- stderr, MTF50 +- stderr (lp/mm), pitch")
    for r in recs:
        rows.append(r)
        print(f"{r['file']:14s} D={r['floating_distance_mm']:4g} angle={r['observation_angle_deg']:3g} n={len(r['edges'])} "
              f"{r['mean_mtf']:.4f} +- {r['mean_mtf_stderr']:.4f}  {r['mean_mtf_f06']:.4f} +- {r['mean_mtf_f06_stderr']:.4f}  "
              f"{r['mtf50_lp_mm']:.3f} +- {r['mtf50_stderr']:.3f}  pitch {r['pixel_pitch_mm']:.5f}")
    csv = Path(args.out) / CSV_PATH
    csv.parent.mkdir(parents=True, exist_ok=True)
    with csv.open("w") as fh:
        fh.write("file,floating_distance_mm,observation_angle_deg,n_edges,mean_mtf_f1,mean_mtf_f1_stderr,"
                 "mean_mtf_f06,mean_mtf_f06_stderr,mtf50_lp_mm,mtf50_stderr,pixel_pitch_mm,square_side_px\n")
        for r in recs:
            fh.write(f"{r['file']},{r['floating_distance_mm']:g},{r['observation_angle_deg']:g},{len(r['edges'])},"
                     f"{r['mean_mtf']:.5f},{r['mean_mtf_stderr']:.5f},{r['mean_mtf_f06']:.5f},"
                     f"{r['mean_mtf_f06_stderr']:.5f},{r['mtf50_lp_mm']:.4f},{r['mtf50_stderr']:.4f},"
                     f"{r['pixel_pitch_mm']:.6f},{r['square_side_px'] if r['square_side_px'] else float('nan'):.2f}\n")
    print(f"wrote {csv}")
    fits = {}
    for key, label in (("mean_mtf", "f<=1"), ("mean_mtf_f06", "f<=0.6")):
        x = np.array([r["floating_distance_mm"] for r in zero], float)
        y = np.array([r[key] for r in zero])
        s = np.array([r[key + "_stderr"] for r in zero])
        fit = weighted_line(x, y, s)
        fits[key] = fit
        print(f"weighted line ({label}, 0 deg, {len(x)} photos incl. both L=300): slope {fit['slope'] * 100:+.4f} "
              f"+- {fit['slope_err'] * 100:.4f} per 100 mm (x sqrt(chi2/dof): +- {fit['slope_err_scaled'] * 100:.4f}), "
              f"chi2/dof {fit['chi2_dof']:.2f} (dof {fit['dof']})")
    a, b = (r for r in zero if r["floating_distance_mm"] == 300)
    for key in ("mean_mtf", "mean_mtf_f06", "mtf50_lp_mm"):
        ek = "mtf50_stderr" if key == "mtf50_lp_mm" else key + "_stderr"
        d = a[key] - b[key]
        e = math.hypot(a[ek], b[ek])
        print(f"L=300 shots {a['file']} - {b['file']}: {key} {d:+.4f} +- {e:.4f} ({abs(d) / e:.1f} sigma)")
    for r in (a, b):
        print(f"  {r['file']}: square side {r['square_side_px']:.1f} px, corners {r['square_corners'][0]}, "
              f"edge MTFs {r['edge_mean_mtf']}, angles {r['edge_angles_deg']}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for key, colour, label in (("mean_mtf", "C0", "mean MTF, f <= 1 lp/mm"), ("mean_mtf_f06", "C1", "mean MTF, f <= 0.6 lp/mm")):
        x = np.array([r["floating_distance_mm"] for r in zero], float)
        y = np.array([r[key] for r in zero])
        s = np.array([r[key + "_stderr"] for r in zero])
        ax.errorbar(x, y, s, fmt="o", color=colour, capsize=3, label=label + " (0 deg)")
        fit = fits[key]
        xx = np.linspace(x.min(), x.max(), 2)
        ax.plot(xx, fit["intercept"] + fit["slope"] * xx, "-", color=colour, lw=1,
                label=f"weighted line: slope {fit['slope'] * 100:+.3f} +- {fit['slope_err'] * 100:.3f} /100 mm, chi2/dof {fit['chi2_dof']:.1f}")
        for r in recs:
            if r["observation_angle_deg"]:
                ax.errorbar(r["floating_distance_mm"] + 4.0 * r["observation_angle_deg"] / 5, r[key],
                            r[key + "_stderr"], fmt="s", mfc="none", color=colour, capsize=2)
    ax.annotate("open squares: L = 300 mm at 5 and 10 deg", (315, 0.30), fontsize=8)
    ax.set_xlabel("floating distance L (mm; 10 x the lab's label D in cm)")
    ax.set_ylabel("mean MTF (per photo, +- spread of its edges)")
    ax.set_title("Real MMAP captures (uec-2024-09-06), chart square edges")
    ax.set_ylim(0.25, 0.86)
    ax.legend(fontsize=6.5, loc="upper right", ncol=1)
    fig.tight_layout()
    out = Path(args.out) / FIGURE_PATH
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    if args.photos:
        tone_curves(Path(args.photos), zero)
    return 0


def tone_curves(photos: Path, zero: list[dict]) -> None:
    """MTF50 and mean MTF with the inverse sRGB curve, a 2.2 power law and no linearisation."""
    import cv2

    import dataclasses

    from airr.mtf.chart import find_chart_square, measure_chart_square, square_levels
    from airr.mtf.io import srgb_to_linear

    curves = {"srgb": srgb_to_linear, "gamma2.2": lambda v: v**2.2, "none": lambda v: v}
    bgr = np.array([0.0722, 0.7152, 0.2126])
    table = []
    for r in zero:
        codes = cv2.imread(str(photos / r["file"]))
        out = {}
        square = None
        for name, curve in curves.items():
            lut = curve(np.arange(256) / 255.0).astype(np.float32)
            img = (lut[codes] @ bgr.astype(np.float32)).astype(np.float64)
            if square is None:
                square = find_chart_square(img)
            # the same corners and ROIs for every curve (found on the sRGB decoding), the
            # square's levels measured again on each decoding
            dark, lit = square_levels(img, square.corners)
            sq = dataclasses.replace(square, dark_level=dark, lit_level=lit)
            m = measure_chart_square(img, sq, r["pixel_pitch_mm"])
            out[name] = (m.mtf50, m.mean_mtf[1.0], m.n_edges)
        table.append((r["file"], out))
        print(f"{r['file']:14s} " + "  ".join(f"{k}: MTF50 {v[0]:.3f} mean {v[1]:.4f} (n {v[2]})" for k, v in out.items()))
    for ref, other in (("srgb", "gamma2.2"), ("srgb", "none")):
        d50 = np.array([o[other][0] / o[ref][0] - 1 for _, o in table])
        dm = np.array([o[other][1] - o[ref][1] for _, o in table])
        print(f"{other} vs {ref}: MTF50 {100 * d50.mean():+.1f} % (range {100 * d50.min():+.1f} .. {100 * d50.max():+.1f} %), "
              f"mean MTF {dm.mean():+.4f} (range {dm.min():+.4f} .. {dm.max():+.4f})")


if __name__ == "__main__":
    raise SystemExit(main())
