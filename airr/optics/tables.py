"""Regenerates or checks the bundled ray-shift tables (``data/ray_shift_tables.npz``).

Usage::

    python -m airr.optics.tables                 # regenerate the committed tables
    python -m airr.optics.tables --n-rays-per-cell 200000 --seed 3 --out /tmp/t.npz
    python -m airr.optics.tables --check         # the committed tables against fresh rays

``--check`` loads the table, checks its normal-incidence cells against the closed forms
(efficiency 2/3, max |shift| 2 sqrt(2)/3 c, mean |shift| (2 sqrt(2)/3)(1/3 + ln(3)/4) c), then
re-simulates a small grid of its cells with an independent seed and compares them
statistically: the efficiency by a two-sample binomial z-score and the |shift| distribution by
the Kolmogorov-Smirnov distance at the table's quantile knots, D = max_k |F_fresh(Q_k) - p_k|,
against the two-sample bound c(alpha) sqrt(1/n_fresh + 1/n_table). It exits 0 when all agree,
1 on a disagreement and 2 when the table cannot be read.

Conventions: :mod:`airr.optics.corner_cube`; table layout: :mod:`airr.optics.ray_shift_table`.
"""
from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from airr.optics.ray_shift_table import (
    DEFAULT_N_QUANTILES,
    DEFAULT_PHI_DEG,
    DEFAULT_THETA_DEG,
    RayShiftTable,
    _cell_samples,
    default_table_path,
)

__all__ = ["CellCheck", "CheckReport", "check_table", "main"]

DEFAULT_N_RAYS_PER_CELL = 2_000_000
"""Rays per cell of the committed tables."""
CHECK_THETA_DEG = (0.0, 16.0, 32.0, 48.0)
"""Internal angles the check re-simulates (a sub-grid of the bundled table)."""
CHECK_PHI_DEG = (0.0, 20.0, 40.0)
"""Azimuths the check re-simulates."""
Z_LIMIT = 4.0
"""Largest |z| of an efficiency difference that passes (per cell, two-sided p ~ 6e-5)."""
KS_ALPHA = 1e-3
"""False-alarm probability per cell of the KS test."""

MEAN_SHIFT_NORMAL = 2.0 * math.sqrt(2.0) / 3.0 * (1.0 / 3.0 + math.log(3.0) / 4.0)
"""Mean |shift| at normal incidence, units of c: 2 x the mean distance from the centre of the
regular hexagon of circumradius sqrt(2)/3."""
MAX_SHIFT_NORMAL = 2.0 * math.sqrt(2.0) / 3.0
"""Largest |shift| at normal incidence, units of c (twice the hexagon's circumradius)."""
EFFICIENCY_NORMAL = 2.0 / 3.0
"""Retro efficiency at normal incidence (the hexagon's share of the triangle)."""


@dataclass(frozen=True)
class CellCheck:
    """One re-simulated cell of :func:`check_table`.

    Attributes:
        theta_deg, phi_deg: The cell, degrees.
        efficiency_table, efficiency_fresh: Retro efficiencies.
        z: Two-sample binomial z-score of their difference.
        ks_distance: KS distance at the quantile knots (NaN when a side has no rays).
        ks_limit: Its pass limit.
        n_fresh: Retroreflected rays in the fresh simulation.
        ok: Both tests pass.
    """

    theta_deg: float
    phi_deg: float
    efficiency_table: float
    efficiency_fresh: float
    z: float
    ks_distance: float
    ks_limit: float
    n_fresh: int
    ok: bool


@dataclass(frozen=True)
class CheckReport:
    """Outcome of :func:`check_table`.

    Attributes:
        cells: The re-simulated cells.
        normal_incidence: (name, table value, exact value, tolerance, ok) rows.
        n_rays_per_cell: Rays per fresh cell.
        seed: Seed of the fresh simulation.
        seconds: Time the fresh simulation took.
        ok: Everything passes.
    """

    cells: tuple[CellCheck, ...]
    normal_incidence: tuple[tuple[str, float, float, float, bool], ...]
    n_rays_per_cell: int
    seed: int
    seconds: float

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.cells) and all(row[-1] for row in self.normal_incidence)


def _ks_at_knots(fresh: np.ndarray, knots: np.ndarray, levels: np.ndarray) -> float:
    """max_k |F_fresh(Q_k) - p_k| with F_fresh the empirical CDF of the fresh sample."""
    fresh = np.sort(fresh)
    below = np.searchsorted(fresh, knots, side="left") / fresh.size
    at_or_below = np.searchsorted(fresh, knots, side="right") / fresh.size
    # the empirical CDF jumps at sample values: take the side nearer p_k
    return float(np.max(np.minimum(np.abs(below - levels), np.abs(at_or_below - levels))))


def check_table(
    table: RayShiftTable,
    n_rays_per_cell: int = 200_000,
    seed: int | None = None,
    theta_deg: Sequence[float] = CHECK_THETA_DEG,
    phi_deg: Sequence[float] = CHECK_PHI_DEG,
) -> CheckReport:
    """Compares a table with a fresh simulation of a few of its cells (see the module doc).

    Args:
        table: The table to check; its cells must include every (theta_deg, phi_deg) pair.
        n_rays_per_cell: Rays per fresh cell, > 0.
        seed: Seed of the fresh rays; ``None``: the table's seed + 1 (independent rays).
        theta_deg, phi_deg: The cells to re-simulate (grid nodes of the table).

    Returns:
        A :class:`CheckReport`.

    Raises:
        ValueError: if a requested cell is not a node of the table.
    """
    api = "airr.optics.tables.check_table()"
    if seed is None:
        seed = int(table.metadata.get("seed", 0)) + 1
    n_table = table.n_rays_per_cell
    levels = table.levels
    c_alpha = math.sqrt(-math.log(KS_ALPHA / 2.0) / 2.0)

    rows = []
    ni = list(np.flatnonzero(np.isclose(table.theta_deg, 0.0)))
    if ni:
        i = ni[0]
        n_ref = n_table or 1
        eff = float(table.efficiency[i].mean())  # every phi is the same cell at theta = 0
        eff_tol = 5.0 * math.sqrt(EFFICIENCY_NORMAL * (1 - EFFICIENCY_NORMAL) / (n_ref * table.phi_deg.size))
        rows.append(("efficiency", eff, EFFICIENCY_NORMAL, eff_tol, abs(eff - EFFICIENCY_NORMAL) <= eff_tol))
        smax = float(table.quantiles[i, :, -1].max())
        rows.append(("max |shift| / c", smax, MAX_SHIFT_NORMAL, 0.005,
                     -0.005 <= smax - MAX_SHIFT_NORMAL <= 1e-9))
        mean = float(table.mean_shift[i].mean())
        # std of |shift| at normal incidence is about 0.2 c
        mean_tol = 5.0 * 0.2 / math.sqrt(EFFICIENCY_NORMAL * n_ref * table.phi_deg.size)
        rows.append(("mean |shift| / c", mean, MEAN_SHIFT_NORMAL, mean_tol, abs(mean - MEAN_SHIFT_NORMAL) <= mean_tol))

    cells = []
    t0 = time.perf_counter()
    for th in theta_deg:
        i = np.flatnonzero(np.isclose(table.theta_deg, th))
        for ph in phi_deg:
            j = np.flatnonzero(np.isclose(table.phi_deg, ph))
            if i.size == 0 or j.size == 0:
                raise ValueError(f"{api}: ({th!r}, {ph!r}) degrees is not a cell of the table.")
            i0, j0 = int(i[0]), int(j[0])
            fresh = _cell_samples(float(th), float(ph), n_rays_per_cell, seed, i0, j0)
            e_t = float(table.efficiency[i0, j0])
            e_f = fresh.size / n_rays_per_cell
            n_t_rays = n_table or n_rays_per_cell
            pooled = (e_t * n_t_rays + fresh.size) / (n_t_rays + n_rays_per_cell)
            var = pooled * (1.0 - pooled) * (1.0 / n_t_rays + 1.0 / n_rays_per_cell)
            z = 0.0 if var == 0.0 else (e_f - e_t) / math.sqrt(var)
            n_tab_retro = int(table.n_retroreflected[i0, j0])
            if fresh.size and n_tab_retro != 0:
                n_tab_retro = n_tab_retro if n_tab_retro > 0 else round(e_t * n_t_rays)
                d = _ks_at_knots(fresh, table.quantiles[i0, j0], levels)
                limit = c_alpha * math.sqrt(1.0 / fresh.size + 1.0 / max(n_tab_retro, 1))
            else:
                d, limit = math.nan, math.nan
            ok = abs(z) <= Z_LIMIT and (math.isnan(d) or d <= limit)
            cells.append(CellCheck(float(th), float(ph), e_t, e_f, z, d, limit, int(fresh.size), ok))
    return CheckReport(tuple(cells), tuple(rows), int(n_rays_per_cell), int(seed), time.perf_counter() - t0)


def format_report(table: RayShiftTable, report: CheckReport) -> str:
    """A short human-readable summary of a :class:`CheckReport`."""
    n_t, n_p, n_q = table.quantiles.shape
    meta = table.metadata
    n_table = table.n_rays_per_cell
    lines = [
        "airr ray-shift table check",
        f"  table : {table.path or '(in memory)'}",
        f"          {n_t} x {n_p} cells (theta {table.theta_deg[0]:g}..{table.theta_deg[-1]:g} deg internal, "
        f"phi {table.phi_deg[0]:g}..{table.phi_deg[-1]:g} deg), {n_q} quantiles,\n"
        f"          {n_table:,} rays/cell, seed {meta.get('seed', '?')}, made {str(meta.get('date', '?'))[:10]}"
        if n_table else f"          {n_t} x {n_p} cells, {n_q} quantiles",
        f"  fresh : {len(report.cells)} cells x {report.n_rays_per_cell:,} rays, seed {report.seed}, "
        f"{report.seconds:.1f} s",
        "",
    ]
    if report.normal_incidence:
        lines.append("  normal incidence      table     exact     tol")
        for name, value, exact, tol, ok in report.normal_incidence:
            lines.append(f"  {name:<18} {value:8.5f}  {exact:8.5f}  {tol:6.4f}   {'ok' if ok else 'FAIL'}")
        lines.append("")
    lines.append("  cell (deg)        efficiency               |shift| KS distance")
    lines.append("  theta    phi    table    fresh      z       D      limit")
    for c in report.cells:
        ks = " no retro rays  " if math.isnan(c.ks_distance) else f"{c.ks_distance:7.4f}  {c.ks_limit:7.4f}"
        lines.append(
            f"  {c.theta_deg:5.1f}  {c.phi_deg:5.1f}   {c.efficiency_table:6.4f}   {c.efficiency_fresh:6.4f}"
            f"  {c.z:+5.2f}   {ks}   {'ok' if c.ok else 'FAIL'}"
        )
    lines.append("")
    n_bad = sum(not c.ok for c in report.cells) + sum(not r[-1] for r in report.normal_incidence)
    if report.ok:
        lines.append("PASS: the table agrees with a fresh simulation "
                     f"(|z| <= {Z_LIMIT:g}, KS at alpha = {KS_ALPHA:g} per cell).")
    else:
        lines.append(f"FAIL: {n_bad} check(s) disagree; regenerate with `python -m airr.optics.tables`.")
    return "\n".join(lines)


def _command_line(args: argparse.Namespace) -> str:
    out = [] if args.out is None else ["--out", str(args.out)]
    return " ".join(["python -m airr.optics.tables", "--n-rays-per-cell", str(args.n_rays_per_cell),
                     "--seed", str(args.seed), *out])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m airr.optics.tables``; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m airr.optics.tables",
        description="Regenerate the corner-cube ray-shift tables, or check the committed ones.",
    )
    parser.add_argument("--check", action="store_true",
                        help="check the table (default: the bundled one) against fresh rays instead")
    parser.add_argument("--n-rays-per-cell", type=int, default=None, metavar="N",
                        help=f"rays per cell (default {DEFAULT_N_RAYS_PER_CELL:,}; with --check 200,000)")
    parser.add_argument("--seed", type=int, default=None, metavar="SEED",
                        help="random seed (default 0; with --check the table's seed + 1)")
    parser.add_argument("--out", type=pathlib.Path, default=None, metavar="PATH",
                        help=f"table to write, or with --check to read (default {default_table_path()})")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, metavar="N",
                        help="worker processes for regeneration (default: all CPUs)")
    args = parser.parse_args(argv)

    if args.check:
        try:
            table = RayShiftTable.load(args.out)
        except (FileNotFoundError, ValueError) as exc:
            print(f"airr ray-shift table check\nERROR: {exc}", file=sys.stderr)
            return 2
        try:
            report = check_table(table, args.n_rays_per_cell or 200_000, args.seed)
        except ValueError as exc:
            print(f"airr ray-shift table check\nERROR: {exc}", file=sys.stderr)
            return 2
        print(format_report(table, report))
        return 0 if report.ok else 1

    args.n_rays_per_cell = DEFAULT_N_RAYS_PER_CELL if args.n_rays_per_cell is None else args.n_rays_per_cell
    args.seed = 0 if args.seed is None else args.seed
    out = args.out or default_table_path()
    n_cells = DEFAULT_THETA_DEG.size * DEFAULT_PHI_DEG.size
    print(f"airr ray-shift tables: {n_cells} cells x {args.n_rays_per_cell:,} rays, seed {args.seed}, "
          f"{args.jobs} job(s) -> {out}")

    def progress(done: int, total: int) -> None:
        print(f"\r  theta rows {done}/{total}", end="" if done < total else "\n", flush=True)

    t0 = time.perf_counter()
    try:
        table = RayShiftTable.generate(args.n_rays_per_cell, args.seed, DEFAULT_THETA_DEG, DEFAULT_PHI_DEG,
                                       DEFAULT_N_QUANTILES, jobs=args.jobs, progress=progress)
        table.metadata["command"] = _command_line(args)
        table.save(out)
    except (ValueError, OSError) as exc:
        print(f"ERROR: {exc}", file=sys.stderr)
        return 2
    dt = time.perf_counter() - t0
    rays = n_cells * args.n_rays_per_cell
    print(f"  wrote {out} ({out.stat().st_size / 1024:.0f} KiB) and {out.with_suffix('.json').name} "
          f"in {dt:.1f} s ({rays / dt / 1e6:.1f} M rays/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
