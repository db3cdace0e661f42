"""Draws the README's figure: mid-air images of a slanted edge at three floating distances
(the renderer) and their MTF curves, measured by the exact ISO 12233 estimator.

    python3 scripts/readme_figure.py            # writes docs/figures/midair_overview.png

About 10 s on two cores (three 128² renders at 256 spp).
"""
from __future__ import annotations

import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

import airr  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parents[1] / "docs" / "figures" / "midair_overview.png"


def main() -> None:
    distances = (50.0, 150.0, 250.0)
    a, c_mm, mu = 1200.0, 0.5, 0.8
    fig, axes = plt.subplots(1, 4, figsize=(12, 3.0), gridspec_kw={"width_ratios": [1, 1, 1, 1.5]})
    for ax, dist in zip(axes[:3], distances):
        scene = airr.SceneConfig(floating_distance_mm=dist, retroreflector_distance_mm=400.0, spp=256, seed=1)
        with torch.no_grad():
            img = airr.render_midair(scene, a, c_mm, mu).numpy()
        ax.imshow(img, cmap="gray", extent=[-6.4, 6.4, -6.4, 6.4])
        ax.set_title(f"L = {dist:g} mm")
        ax.set_xlabel("x (mm)")
        res = airr.slanted_edge_mtf(img, pixel_pitch=scene.pixel_pitch_mm)
        keep = res.frequencies <= 2.0
        axes[3].plot(res.frequencies[keep], res.mtf[keep], label=f"L = {dist:g} mm, mean MTF(f<=1) {res.mean_mtf(1.0):.3f}")
    axes[0].set_ylabel("y (mm)")
    axes[3].set_xlabel("f (lp/mm at the mid-air image)")
    axes[3].set_ylabel("MTF")
    axes[3].set_ylim(0, 1.02)
    axes[3].legend(fontsize=7)
    axes[3].set_title(f"a = {a:g}/rad, c = {c_mm} mm, d_rr = 400 mm")
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=90)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
