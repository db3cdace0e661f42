"""The fitted model's mean MTF against the floating distance, beside the photos' own.

    python -m airr.bench.real_prediction dataset=DATASET 'results=[RESULTS,...]' [spp=N] [seed=S] [f_max=F] [out=DIR]
    python -m airr.bench.real_prediction dataset=data/real/uec-2024-09-06/dataset \\
        "results=['fit=data/benchmarks/real_mmap_fit/results.json','other=RESULTS']"

``dataset`` (must be given): a folder airr-ingest wrote (the bundled
``data/real/uec-2024-09-06/dataset``). ``results`` (must be given, a list): ``results.json``
of airr-fit runs on it, each with an optional label (``LABEL=PATH``; the label is the text
before the last ``=``, default the results' folder name). Hydra reads an unquoted ``=``
inside a list as a syntax error, so an element with a label (or with parentheses, brackets
or commas) is quoted inside the list and the whole override again for the shell, as above:
``"results=['plate (camera-blur fit)=PATH']"``; plain paths need no inner quotes
(``'results=[a/results.json,b/results.json]'``). For every 0-degree floating distance the
dataset has, each fit's a(0 deg) and c_mm are rendered in the dataset's own scene (its
device, pitch and grid) at ``spp`` samples with a fresh seed, and the render's slanted edge
is measured with the same ISO estimator as every capture; the captures are measured again
the same way (each edge, then their mean at that distance). The prediction carries no
per-photo term: a fit run with ``fit.camera_blur`` is shown twice, as the device alone and
with the median of its capture blurs as one camera blur for every photo (the photos' focus,
which the model cannot know in advance, is the rest).

Prints the table and each prediction's mean absolute percentage error (MAPE) over the
distances, for the mean MTF below ``f_max`` (0.6 lp/mm, the lab's band); writes
``CSV_PATH`` and ``FIGURE_PATH`` under ``out``. A results entry that is not a file or has no
0-degree a, and ``spp`` < 1 or ``f_max`` <= 0, are refused before anything is rendered.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from omegaconf import MISSING

from airr._validate import number
from airr.bench.command import run_command

PROG = "python -m airr.bench.real_prediction"
CSV_PATH = Path("data/real/uec-2024-09-06/model_mean_mtf.csv")
FIGURE_PATH = Path("docs/figures/real_model_mean_mtf.png")


@dataclass
class RealPredictionSettings:
    """The ingested ``dataset``, the fits to predict from (``results``) and the renders' settings."""

    dataset: str = MISSING  #: a folder airr-ingest wrote
    results: list[str] = MISSING  #: results.json of airr-fit runs (LABEL=PATH to name one)
    spp: int = 1024  #: samples per pixel of each prediction's render
    seed: int = 12345  #: the renders' seed (not the fit's)
    f_max: float = 0.6  #: mean MTF over 0 < f <= this (lp/mm)
    out: str = "."  #: folder the two outputs are written under


def _predictions(results: list[str]) -> list[tuple[str, float, float, float]]:
    """``(label, a, c_mm, camera sigma mm)`` per prediction to draw, from the ``results`` entries."""
    out = []
    for item in results:
        label, _, path = item.rpartition("=") if "=" in item else ("", "", item)
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"results entry {path!r} is not a file; allowed: an airr-fit results.json")
        doc = json.loads(p.read_text())
        zero = [e for e in doc.get("angles", []) if abs(float(e["observation_angle_deg"])) < 1e-9]
        if not zero:
            raise ValueError(f"results entry {path!r} has no 0-degree a")
        a, c = float(zero[0]["a"]), float(doc["c_mm"])
        label = label or p.parent.name
        blur = doc.get("uncertainty", {}).get("camera_blur")
        out.append((label, a, c, 0.0))
        if blur:
            sig = float(np.median([v["sigma_mm"] for k, v in blur.items() if k.startswith("0 deg")]))
            out.append((f"{label} + median camera blur {sig:.3f} mm", a, c, sig))
    return out


def _check(s: RealPredictionSettings) -> None:
    """Refuses bad settings and results entries before anything is rendered."""
    number("spp", s.spp, ge=1, integer=True)
    number("f_max", s.f_max, gt=0, unit="lp/mm")
    if not s.results:
        raise ValueError("results=[] is empty; allowed: one airr-fit results.json or more (LABEL=PATH to name one)")
    _predictions(s.results)


def main(argv: list[str] | None = None) -> int:
    """Measures, predicts and writes the two outputs; ``argv`` (``key=value`` overrides) defaults
    to ``sys.argv[1:]``."""
    return run_command(PROG, RealPredictionSettings, _run, argv, check=_check, doc=__doc__)


def _run(args: RealPredictionSettings) -> int:
    import airr
    from airr.data import load_dataset
    from airr.fit.data import from_dataset
    from airr.mtf import slanted_edge_mtf

    try:
        ds = load_dataset(args.dataset)
    except Exception as err:  # noqa: BLE001 - any reason a folder is not a dataset, in one line
        raise ValueError(f"dataset={args.dataset!r}: {' '.join(str(err).split())}") from None
    data = from_dataset(ds)
    preds = _predictions(args.results)
    distances = data.distances(0.0)
    measured = {}
    for d in distances:
        vals = [slanted_edge_mtf(o.midair, o.pixel_pitch_mm).mean_mtf(args.f_max) for o in data.get_all(0.0, d)]
        measured[d] = (float(np.mean(vals)), float(np.std(vals, ddof=1) / math.sqrt(len(vals))), len(vals))
    pitch = float(np.median([o.pixel_pitch_mm for o in data.observations]))
    scene = ds.scene.replace(observation_angle_deg=0.0, image_size_mm=pitch * ds.scene.resolution,
                             spp=int(args.spp))
    model = {}
    for k, (label, a, c, sig) in enumerate(preds):
        row = []
        for i, d in enumerate(distances):
            sc = scene.replace(floating_distance_mm=float(d), edge_blur_mm=math.hypot(scene.edge_blur_mm, sig))
            img = airr.render_midair(sc, a, c, 0.9, spp=int(args.spp), seed=int(args.seed) + 1000 * k + i)
            row.append(slanted_edge_mtf(img.numpy().astype(np.float64), sc.pixel_pitch_mm).mean_mtf(args.f_max))
        model[label] = row
    print(f"mean MTF (0 < f <= {args.f_max:g} lp/mm) at 0 deg, {ds.scene.device}; the captures' edges measured "
          f"again with the ISO estimator (mean +- its standard error over the edges)")
    head = ["L (mm)", "edges", "measured"] + [p[0] for p in preds]
    print(" | ".join(head))
    for i, d in enumerate(distances):
        m, s, n = measured[d]
        print(" | ".join([f"{d:g}", str(n), f"{m:.4f} +- {s:.4f}"] + [f"{model[p[0]][i]:.4f}" for p in preds]))
    mape = {}
    for label, *_ in preds:
        errs = [abs(model[label][i] / measured[d][0] - 1.0) for i, d in enumerate(distances)]
        mape[label] = 100.0 * float(np.mean(errs))
        print(f"MAPE {label}: {mape[label]:.2f} % over {len(distances)} distances")
    csv = Path(args.out) / CSV_PATH
    csv.parent.mkdir(parents=True, exist_ok=True)
    with csv.open("w") as fh:
        fh.write("floating_distance_mm,n_edges,measured,measured_stderr," + ",".join(f'"{p[0]}"' for p in preds) + "\n")
        for i, d in enumerate(distances):
            m, s, n = measured[d]
            fh.write(f"{d:g},{n},{m:.5f},{s:.5f}," + ",".join(f"{model[p[0]][i]:.5f}" for p in preds) + "\n")
        fh.write("MAPE %,,,," + ",".join(f"{mape[p[0]]:.3f}" for p in preds) + "\n")
    print(f"wrote {csv}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    x = np.array(distances, float)
    ax.errorbar(x, [measured[d][0] for d in distances], [measured[d][1] for d in distances], fmt="ko", capsize=3,
                label="photos (mean of their edges)")
    for k, (label, *_rest) in enumerate(preds):
        ax.plot(x, model[label], "-s", ms=3, color=f"C{k}", label=f"{label}: MAPE {mape[label]:.1f} %")
    ax.set_xlabel("floating distance L (mm)")
    ax.set_ylabel(f"mean MTF, f <= {args.f_max:g} lp/mm")
    ax.set_title(f"{Path(args.dataset).resolve().parent.name}: fitted {ds.scene.device.upper()} model against the photos")
    ax.legend(fontsize=6.5)
    fig.tight_layout()
    out = Path(args.out) / FIGURE_PATH
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
