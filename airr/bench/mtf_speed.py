"""Speed of the MTF estimators.

    python -m airr.bench.mtf_speed [repeats=200] [out=data/benchmarks] [against=REV]

Run from the repository root. Prints and writes ``data/benchmarks/mtf_speed.csv`` (``out``:
another folder; relative to the current one).

* exact: :func:`airr.slanted_edge_mtf` on 128 x 128 ROIs (five edges, noise std 0.01),
  median wall time per call over ``repeats`` calls each (target: at most 3 ms).
* surrogate: forward and backward of :func:`airr.surrogate_mtf` on a batch of 16 ROIs,
  float32, 257 frequencies, with the geometry supplied (the optimisation loop's case;
  target: at most 50 ms) and with its own detached fit done inside the call (target: at most
  20 ms), at torch's default thread count (the targets) and at 1 thread (less contention on
  a loaded 2-core machine). "before" is the fit path as it was: the exact NumPy fit
  (:func:`airr.fit_edge_geometry`) of each item, then the surrogate with those geometries;
  "after" is the surrogate's own batched torch fit. Both run in this process, interleaved,
  so they see the same machine load.

``against=REV`` also times the surrogate's own fit as it is at git revision ``REV`` (its
``airr/mtf/_torch_geometry.py`` and ``airr/mtf/surrogate.py``, loaded beside this tree's),
interleaved with this tree's in the same blocks, and prints how far the two MTFs and
gradients differ: a speed change measured under the same load. A revision that cannot be read
is refused before anything is timed or written. A revision with characters outside Hydra's
plain values, or one that reads as a number, is quoted for Hydra as well as for the shell:
``'against="HEAD~1"'``, ``'against="12e4567"'`` (unquoted, ``12e4567`` is the float ``inf``).

The machine's load average is printed too: other processes on a shared 2-core CPU inflate
wall-time medians; the minimum and the process CPU time show the uncontended cost. On an
oversubscribed machine torch's OpenMP threads spin-wait (CPU time = wall time, many times the
idle cost: docs/benchmarks.md, "Figures behind the other modules' docstrings");
``OMP_WAIT_POLICY=PASSIVE python -m airr.bench.mtf_speed`` shows the figures
without that (the variable must be set before torch is imported).
"""
from __future__ import annotations

import csv
import importlib.util
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import torch

from airr._resources import checkout_root
from airr._validate import number
from airr.bench.command import run_command
from airr.mtf import edge_image, fit_edge_geometry, slanted_edge_mtf, surrogate_mtf

PROG = "python -m airr.bench.mtf_speed"

#: The files of the surrogate's own fit that ``against`` loads from another revision.
_FIT_FILES = (("tg", "airr/mtf/_torch_geometry.py"), ("su", "airr/mtf/surrogate.py"))


@dataclass
class MtfSpeedSettings:
    """What is timed and where the CSV goes."""

    repeats: int = 200  #: calls per exact ROI; the surrogate cases take a quarter (at least 20)
    out: str = "data/benchmarks"  #: folder for mtf_speed.csv
    against: str | None = None  #: git revision REV: also time the surrogate's own fit as it is there


def _times(fn, repeats: int, warmup: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Wall and process-CPU milliseconds of each call."""
    for _ in range(warmup):
        fn()
    wall = np.empty(repeats)
    cpu = np.empty(repeats)
    for i in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall[i], cpu[i] = time.perf_counter() - t, time.process_time() - c
    return wall * 1e3, cpu * 1e3


def _sources_at(rev: str) -> dict[str, str]:
    """The text of the surrogate's fit files (:data:`_FIT_FILES`) at git revision ``rev``.

    Raises:
        ValueError: airr is not run from its git checkout, or a file cannot be read at ``rev``.
    """
    root = checkout_root()
    if root is None:  # an installed package: no git history beside it
        raise ValueError(f"against={rev!r} needs airr run from its git checkout (or an editable "
                         "install); this airr is an installed package")
    texts = {}
    for name, rel in _FIT_FILES:
        try:
            texts[name] = subprocess.run(["git", "-C", str(root), "show", f"{rev}:{rel}"], check=True,
                                         capture_output=True, text=True).stdout
        except (OSError, subprocess.CalledProcessError) as e:
            detail = getattr(e, "stderr", "") or str(e)
            raise ValueError(f"against={rev!r}: cannot read {rel} there ({' '.join(detail.split())})") from None
    return texts


def _surrogate_at(rev: str) -> ModuleType:
    """``airr.mtf.surrogate`` as it is at git revision ``rev``, with that revision's torch fit."""
    texts = _sources_at(rev)
    mods = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, _ in _FIT_FILES:
            path = pathlib.Path(tmp) / f"{name}.py"
            path.write_text(texts[name])
            spec = importlib.util.spec_from_file_location(f"_airr_at_{name}", path)
            mod = importlib.util.module_from_spec(spec)
            sys.modules[spec.name] = mod
            spec.loader.exec_module(mod)
            mods[name] = mod
    mods["su"].fit_edge_plan = mods["tg"].fit_edge_plan
    return mods["su"]


def _check(s: MtfSpeedSettings) -> None:
    """Refuses ``repeats`` below 1 and a revision ``against`` that cannot be read, before anything
    is timed or written."""
    number("repeats", s.repeats, ge=1, integer=True)
    if s.against:
        _sources_at(s.against)


def main(argv: list[str] | None = None) -> int:
    """Times the estimators; ``argv`` (``key=value`` overrides) defaults to ``sys.argv[1:]``.
    Exit status 0 when the targets were met, 1 when not (on a loaded machine, load can do that)."""
    return run_command(PROG, MtfSpeedSettings, _run, argv, check=_check, doc=__doc__)


def _run(args: MtfSpeedSettings) -> int:
    old = _surrogate_at(args.against) if args.against else None
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    edges = [(5.0, 1.0), (8.0, 0.5), (12.0, 2.0), (20.0, 4.0), (30.0, 1.5)]
    rois = [edge_image((128, 128), a, width_px=s, low=0.15, high=0.75, noise_std=0.01, rng=rng) for a, s in edges]
    load0 = os.getloadavg()[0]
    rows = []
    runs = [_times(lambda im=im: slanted_edge_mtf(im), args.repeats) for im in rois]
    wall, cpu = np.concatenate([r[0] for r in runs]), np.concatenate([r[1] for r in runs])
    rows.append(("exact 128x128 (per ROI)", np.median(wall), wall.min(), np.median(cpu), 3.0))

    batch = torch.as_tensor(np.stack([rois[i % len(rois)] for i in range(16)]), dtype=torch.float32)
    geom = surrogate_mtf(batch).geometry

    def fwd_bwd(geometry, estimator=surrogate_mtf):
        x = batch.clone().requires_grad_(True)
        out_ = estimator(x, pixel_pitch=0.1, geometry=geometry)
        out_.mean_mtf(1.0).sum().backward()
        return out_.mtf.detach(), x.grad

    def fwd_bwd_numpy_fit():  # the fit path before the surrogate had its own: NumPy fit per item
        x = batch.clone().requires_grad_(True)
        det = x.detach().numpy().astype(np.float64)
        geoms = tuple(fit_edge_geometry(det[i])[0] for i in range(det.shape[0]))
        surrogate_mtf(x, pixel_pitch=0.1, geometry=geoms).mean_mtf(1.0).sum().backward()

    n_sur = max(20, args.repeats // 4)
    threads = torch.get_num_threads()
    for nt in dict.fromkeys([threads, 1]):
        torch.set_num_threads(nt)
        w, c = _times(lambda: fwd_bwd(geom), n_sur)
        rows.append((f"surrogate B=16 fwd+bwd, geometry given, {nt} thr", np.median(w), w.min(), np.median(c), 50.0))
        n_fit = max(10, n_sur // 2)
        before, after = [], []
        at_rev = []
        for _ in range(4):  # interleaved blocks: all see the same load
            before.append(_times(fwd_bwd_numpy_fit, n_fit // 4 + 1))
            after.append(_times(lambda: fwd_bwd(None), n_fit // 4 + 1))
            if old is not None:
                at_rev.append(_times(lambda: fwd_bwd(None, old.surrogate_mtf), n_fit // 4 + 1))
        cases = [("before: NumPy fit per item", before, None), ("after: own torch fit", after, 20.0)]
        if old is not None:
            cases.append((f"own torch fit at {args.against}", at_rev, None))
        for label, runs, target in cases:
            w, c = np.concatenate([r[0] for r in runs]), np.concatenate([r[1] for r in runs])
            rows.append((f"surrogate B=16 fwd+bwd, {label}, {nt} thr", np.median(w), w.min(), np.median(c), target))
    torch.set_num_threads(threads)
    load1 = os.getloadavg()[0]
    if old is not None:
        (m_new, g_new), (m_old, g_old) = fwd_bwd(None), fwd_bwd(None, old.surrogate_mtf)
        print(f"mtf_speed: this tree against {args.against}: max |MTF difference| {float((m_new - m_old).abs().max()):.3g}, "
              f"max |gradient difference| {float((g_new - g_old).abs().max()):.3g}")

    print(f"mtf_speed: torch {torch.__version__}, {torch.get_num_threads()} threads, {os.cpu_count()} CPUs, "
          f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', 'unset')}, load average {load0:.2f} -> {load1:.2f} "
          "(1-minute; above the CPU count, wall times grow with it)")
    ok = True
    with open(out / "mtf_speed.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["case", "median_wall_ms", "min_wall_ms", "median_cpu_ms", "target_ms", "load_average"])
        for name, med, mn, cpu_med, target in rows:
            verdict = "" if target is None else f"(target {target:g} ms: {'met' if med <= target else 'NOT met'})"
            print(f"  {name:62s} wall median {med:7.2f} ms, min {mn:7.2f} ms; CPU median {cpu_med:7.2f} ms {verdict}")
            wr.writerow([name, f"{med:.3f}", f"{mn:.3f}", f"{cpu_med:.3f}", "" if target is None else target,
                         f"{load1:.2f}"])
            if target is not None and (" thr" not in name or name.endswith(f" {threads} thr")):
                ok &= med <= target
    print(f"  targets met: {ok}; wrote {out / 'mtf_speed.csv'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
