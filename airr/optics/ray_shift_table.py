"""Tabulated ray-shift distributions and retro efficiency of a corner-cube sheet.

The frames, angles and units are those of :mod:`airr.optics.corner_cube` (cube edge c = 1,
internal incidence angle theta relative to the sheet normal, azimuth phi from e1 toward e2).
Each table cell (theta_i, phi_j) summarises :func:`~airr.optics.corner_cube.simulate_ray_shift`
with ``orientation="both"`` (the two cell orientations of the sheet, equal numbers of rays):

* ``quantiles[i, j, k]``: the inverse CDF of |shift| (units of c) over the retroreflected
  rays at the probability levels p_k = k / (n_q - 1); ``[..., 0]`` is the minimum,
  ``[..., -1]`` the maximum;
* ``mean_shift[i, j]``: the mean |shift| (units of c);
* ``efficiency[i, j]``: the retroreflected fraction of the rays entering the aperture;
* ``n_retroreflected[i, j]``: how many of the ``n_rays_per_cell`` rays retroreflected.

A cell where no ray retroreflected (beyond the cut-off angle of that azimuth) has efficiency 0
and holds a copy of the quantiles and mean of the nearest smaller theta at the same phi that
has retroreflected rays, so that samples stay finite and interpolation stays continuous; such
samples carry zero weight through the efficiency.

Interpolation (NumPy and Dr.Jit alike): linear in theta (the grid must be uniform), periodic
and linear in phi (a uniform grid over one 60-degree period: the sheet's symmetry, checked by
the tests), and linear in u over the quantile levels. Mixing quantile functions rather than
CDFs moves the distribution smoothly between cells (displacement interpolation).
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import multiprocessing
import os
import pathlib
import re
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from airr._validate import number
from airr.optics.corner_cube import simulate_shift_magnitudes

__all__ = [
    "DEFAULT_N_QUANTILES",
    "DEFAULT_PHI_DEG",
    "DEFAULT_THETA_DEG",
    "FORMAT_VERSION",
    "PHI_PERIOD_DEG",
    "RayShiftTable",
    "default_table_path",
    "sidecar_path",
]

FORMAT_VERSION = 1
"""Version of the .npz/.json layout written by :meth:`RayShiftTable.save`."""
PHI_PERIOD_DEG = 60.0
"""Azimuthal period of the sheet (two cell orientations), degrees."""
DEFAULT_THETA_DEG = np.arange(0.0, 50.0 + 1e-9, 2.0)
"""Internal incidence angles of the bundled table, degrees: 0, 2, ..., 50."""
DEFAULT_PHI_DEG = np.arange(0.0, 60.0 - 1e-9, 5.0)
"""Azimuths of the bundled table, degrees: 0, 5, ..., 55."""
DEFAULT_N_QUANTILES = 129
"""Quantile levels per cell of the bundled table."""

for _a in (DEFAULT_THETA_DEG, DEFAULT_PHI_DEG):
    _a.setflags(write=False)

_ARRAYS = ("theta_deg", "phi_deg", "quantiles", "mean_shift", "efficiency", "n_retroreflected")
_ENV_PATH = "AIRR_RAY_SHIFT_TABLE"


def default_table_path() -> pathlib.Path:
    """Where :meth:`RayShiftTable.load` looks when given no path.

    ``$AIRR_RAY_SHIFT_TABLE`` if set, else the bundled ``data/ray_shift_tables.npz``
    (the checkout's, or the installed package's copy: :mod:`airr._resources`).
    """
    env = os.environ.get(_ENV_PATH)
    if env:
        return pathlib.Path(env).expanduser()
    from airr._resources import data_path

    return data_path("ray_shift_tables.npz")


def sidecar_path(path: str | os.PathLike) -> pathlib.Path:
    """The JSON sidecar that goes with a table file: the same name ending in ``.json``."""
    return pathlib.Path(path).with_suffix(".json")


# --------------------------------------------------------------------------------------------
# generation
# --------------------------------------------------------------------------------------------


def _cell_rng(seed: int, i_theta: int, i_phi: int) -> np.random.Generator:
    """An independent stream per cell: the table does not depend on the order or the jobs."""
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(i_theta, i_phi)))


def _cell_samples(theta_deg: float, phi_deg: float, n_rays: int, seed: int, i_theta: int, i_phi: int):
    """|shift| of the retroreflected rays of one cell (both orientations), shape (N,)."""
    s, _ = simulate_shift_magnitudes(theta_deg, phi_deg, n_rays, _cell_rng(seed, i_theta, i_phi), "both")
    return s


def _summarise(s: np.ndarray, levels: np.ndarray) -> tuple[np.ndarray, float, int]:
    if s.size == 0:
        return np.full(levels.size, np.nan), math.nan, 0
    return np.quantile(s, levels), float(s.mean()), int(s.size)


def _theta_row(args) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quantiles (n_p, n_q), means (n_p,), counts (n_p,) of one theta row (a worker task)."""
    theta, i_theta, phis, n_rays, seed, levels = args
    q = np.empty((len(phis), levels.size))
    mean = np.empty(len(phis))
    count = np.empty(len(phis), dtype=np.int64)
    for j, phi in enumerate(phis):
        q[j], mean[j], count[j] = _summarise(_cell_samples(theta, phi, n_rays, seed, i_theta, j), levels)
    return q, mean, count


def _fill_empty_cells(q: np.ndarray, mean: np.ndarray, count: np.ndarray) -> None:
    """In place: cells without retroreflected rays copy the nearest smaller theta (same phi)."""
    n_t, n_p = count.shape
    for j in range(n_p):
        last = None
        for i in range(n_t):
            if count[i, j] > 0:
                last = i
            elif last is not None:
                q[i, j], mean[i, j] = q[last, j], mean[last, j]
            else:  # nothing to copy from (a grid that starts beyond the cut-off)
                q[i, j], mean[i, j] = 0.0, 0.0


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _json_text(meta: dict[str, Any]) -> str:
    """Indented JSON with short lists (array shapes) kept on one line."""
    text = json.dumps(meta, indent=2)
    return re.sub(r"\[\s+([^\[\]{}\"]*?)\s+\]", lambda m: "[" + re.sub(r"\s+", " ", m.group(1)) + "]", text) + "\n"


def _as_drjit_float(value):
    """A detached ``mi.Float``; a Python number becomes an opaque value, not a kernel literal."""
    import drjit as dr
    import mitsuba as mi

    if isinstance(value, (int, float, np.integer, np.floating)):
        return dr.opaque(mi.Float, float(value))
    return dr.detach(mi.Float(value))


# --------------------------------------------------------------------------------------------
# the table
# --------------------------------------------------------------------------------------------


def _uniform_step(api: str, name: str, x: np.ndarray) -> float:
    steps = np.diff(x)
    if np.any(steps <= 0):
        raise ValueError(f"{api}: {name} must be strictly increasing, got {x.tolist()!r}.")
    step = float((x[-1] - x[0]) / (x.size - 1))
    if np.max(np.abs(steps - step)) > 1e-9 * max(1.0, abs(step)):
        raise ValueError(f"{api}: {name} must be uniformly spaced, got {x.tolist()!r}.")
    return step


class RayShiftTable:
    """|shift| quantiles, mean |shift| and retro efficiency on a (theta, phi) grid.

    See the module docstring for what a cell holds and how it is interpolated. Arrays are
    read-only; build a new table to change them.

    Args:
        theta_deg: Shape (n_t,), internal incidence angles, degrees, uniform, increasing,
            in [0, 90), n_t >= 2.
        phi_deg: Shape (n_p,), azimuths, degrees, uniform with step 60 / n_p (one period),
            phi_deg[0] in [0, 60).
        quantiles: Shape (n_t, n_p, n_q), units of c, n_q >= 2, non-decreasing along the last
            axis, >= 0: the inverse CDF of |shift| at p_k = k / (n_q - 1).
        mean_shift: Shape (n_t, n_p), units of c.
        efficiency: Shape (n_t, n_p), in [0, 1].
        n_retroreflected: Shape (n_t, n_p), int, optional: retroreflected rays per cell.
        metadata: Provenance (seed, rays per cell, date, ...), written to the JSON sidecar.

    Raises:
        ValueError: for arrays of the wrong shape, non-finite or out-of-range values or a
            grid that is not as described.
    """

    def __init__(
        self,
        theta_deg: np.ndarray,
        phi_deg: np.ndarray,
        quantiles: np.ndarray,
        mean_shift: np.ndarray,
        efficiency: np.ndarray,
        n_retroreflected: np.ndarray | None = None,
        metadata: dict[str, Any] | None = None,
    ) -> None:
        api = "RayShiftTable()"
        theta = np.array(theta_deg, dtype=np.float64).reshape(-1) if np.ndim(theta_deg) <= 1 else None
        phi = np.array(phi_deg, dtype=np.float64).reshape(-1) if np.ndim(phi_deg) <= 1 else None
        if theta is None or theta.size < 2:
            raise ValueError(f"{api}: theta_deg must be 1-D with at least 2 angles, got shape {np.shape(theta_deg)}.")
        if phi is None or phi.size < 1:
            raise ValueError(f"{api}: phi_deg must be 1-D with at least 1 angle, got shape {np.shape(phi_deg)}.")
        if not (np.all(np.isfinite(theta)) and theta[0] >= 0.0 and theta[-1] < 90.0):
            raise ValueError(f"{api}: theta_deg must be finite and in [0, 90) degrees, got {theta.tolist()!r}.")
        dt = _uniform_step(api, "theta_deg", theta)
        if not (np.all(np.isfinite(phi)) and 0.0 <= phi[0] < PHI_PERIOD_DEG):
            raise ValueError(f"{api}: phi_deg must be finite with phi_deg[0] in [0, 60), got {phi.tolist()!r}.")
        dp = PHI_PERIOD_DEG / phi.size
        if np.max(np.abs(phi - (phi[0] + dp * np.arange(phi.size)))) > 1e-9:
            raise ValueError(
                f"{api}: phi_deg must cover one 60-degree period uniformly (step 60/n_p = {dp:g}), "
                f"got {phi.tolist()!r}."
            )
        n_t, n_p = theta.size, phi.size
        q = np.array(quantiles, dtype=np.float64)
        if q.ndim != 3 or q.shape[:2] != (n_t, n_p) or q.shape[2] < 2:
            raise ValueError(
                f"{api}: quantiles must have shape (n_t, n_p, n_q) = ({n_t}, {n_p}, >=2), got {q.shape}."
            )
        if not np.all(np.isfinite(q)) or np.any(q < 0.0) or np.any(np.diff(q, axis=2) < 0.0):
            raise ValueError(f"{api}: quantiles must be finite, >= 0 and non-decreasing along the last axis.")
        arrays = {}
        for name, value in (("mean_shift", mean_shift), ("efficiency", efficiency)):
            a = np.array(value, dtype=np.float64)
            if a.shape != (n_t, n_p):
                raise ValueError(f"{api}: {name} must have shape (n_t, n_p) = ({n_t}, {n_p}), got {a.shape}.")
            if not np.all(np.isfinite(a)) or np.any(a < 0.0):
                raise ValueError(f"{api}: {name} must be finite and >= 0.")
            arrays[name] = a
        if np.any(arrays["efficiency"] > 1.0):
            raise ValueError(f"{api}: efficiency must be in [0, 1], got a maximum of {arrays['efficiency'].max()!r}.")
        if n_retroreflected is None:
            count = np.full((n_t, n_p), -1, dtype=np.int64)  # unknown
        else:
            count = np.array(n_retroreflected)
            if count.shape != (n_t, n_p) or not np.issubdtype(count.dtype, np.integer):
                raise ValueError(
                    f"{api}: n_retroreflected must be an integer array of shape ({n_t}, {n_p}), "
                    f"got {count.dtype} {count.shape}."
                )
            count = count.astype(np.int64)
        self._theta, self._phi, self._q = theta, phi, q
        self._mean, self._eff, self._count = arrays["mean_shift"], arrays["efficiency"], count
        for a in (self._theta, self._phi, self._q, self._mean, self._eff, self._count):
            a.setflags(write=False)
        self._dtheta, self._dphi = dt, dp
        self.metadata: dict[str, Any] = dict(metadata or {})
        self.path: pathlib.Path | None = None  # the file it was loaded from
        self._dr_cache: dict[str, Any] = {}

    # ---- arrays --------------------------------------------------------------------------
    @property
    def theta_deg(self) -> np.ndarray:
        """Shape (n_t,), degrees."""
        return self._theta

    @property
    def phi_deg(self) -> np.ndarray:
        """Shape (n_p,), degrees."""
        return self._phi

    @property
    def quantiles(self) -> np.ndarray:
        """Shape (n_t, n_p, n_q), units of c."""
        return self._q

    @property
    def mean_shift(self) -> np.ndarray:
        """Shape (n_t, n_p), units of c."""
        return self._mean

    @property
    def efficiency(self) -> np.ndarray:
        """Shape (n_t, n_p), retroreflected fraction."""
        return self._eff

    @property
    def n_retroreflected(self) -> np.ndarray:
        """Shape (n_t, n_p), int; -1 where unknown."""
        return self._count

    @property
    def levels(self) -> np.ndarray:
        """Shape (n_q,): the probability levels p_k = k / (n_q - 1)."""
        return np.linspace(0.0, 1.0, self._q.shape[2])

    @property
    def n_rays_per_cell(self) -> int | None:
        """Rays traced per cell, from the metadata (None if unknown)."""
        n = self.metadata.get("n_rays_per_cell")
        return None if n is None else int(n)

    def __repr__(self) -> str:
        n_t, n_p, n_q = self._q.shape
        return (
            f"RayShiftTable(theta_deg={self._theta[0]:g}..{self._theta[-1]:g} ({n_t}), "
            f"phi_deg={self._phi[0]:g}..{self._phi[-1]:g} ({n_p}), n_quantiles={n_q}, "
            f"n_rays_per_cell={self.n_rays_per_cell})"
        )

    # ---- generation ----------------------------------------------------------------------
    @classmethod
    def generate(
        cls,
        n_rays_per_cell: int,
        seed: int = 0,
        theta_deg: Sequence[float] | np.ndarray = DEFAULT_THETA_DEG,
        phi_deg: Sequence[float] | np.ndarray = DEFAULT_PHI_DEG,
        n_quantiles: int = DEFAULT_N_QUANTILES,
        jobs: int = 1,
        progress: Callable[[int, int], None] | None = None,
    ) -> RayShiftTable:
        """Simulates every cell and builds a table.

        Each cell traces ``n_rays_per_cell`` rays (both cell orientations, half each) from its
        own random stream, derived from ``seed`` and the cell's indices, so the result does not
        depend on ``jobs``.

        Args:
            n_rays_per_cell: Rays entering the aperture per cell, > 0.
            seed: Non-negative integer seed.
            theta_deg: Internal incidence angles, degrees (see the class for the grid rules).
            phi_deg: Azimuths, degrees, one 60-degree period.
            n_quantiles: Quantile levels per cell, >= 2.
            jobs: Worker processes (1: in this process).
            progress: Called as ``progress(rows_done, rows_total)`` after each theta row.

        Raises:
            ValueError: for a bad count, seed, grid or number of quantiles.
        """
        api = "RayShiftTable.generate()"
        for name, value, low in (("n_rays_per_cell", n_rays_per_cell, 1), ("n_quantiles", n_quantiles, 2),
                                 ("jobs", jobs, 1), ("seed", seed, 0)):
            number(f"{api}: {name}", value, integer=True, ge=low)
        theta = np.asarray(theta_deg, dtype=np.float64)
        phi = np.asarray(phi_deg, dtype=np.float64)
        levels = np.linspace(0.0, 1.0, int(n_quantiles))
        try:  # validate the grid before spending time on it
            cls(theta, phi, np.zeros((theta.size, phi.size, levels.size)), np.zeros((theta.size, phi.size)),
                np.zeros((theta.size, phi.size)))
        except ValueError as exc:
            raise ValueError(f"{api}: {str(exc).removeprefix('RayShiftTable(): ')}") from None
        t0 = time.perf_counter()
        tasks = [(float(t), i, phi.tolist(), int(n_rays_per_cell), int(seed), levels) for i, t in enumerate(theta)]
        rows = []
        if jobs == 1:
            for k, task in enumerate(tasks):
                rows.append(_theta_row(task))
                if progress:
                    progress(k + 1, len(tasks))
        else:
            # fork is cheap, but not after Dr.Jit started its thread pool in this process
            ctx = multiprocessing.get_context("spawn" if "drjit" in sys.modules else "fork")
            with ProcessPoolExecutor(max_workers=int(jobs), mp_context=ctx) as pool:
                for k, row in enumerate(pool.map(_theta_row, tasks)):
                    rows.append(row)
                    if progress:
                        progress(k + 1, len(tasks))
        q = np.stack([r[0] for r in rows])
        mean = np.stack([r[1] for r in rows])
        count = np.stack([r[2] for r in rows])
        _fill_empty_cells(q, mean, count)
        metadata = {
            "seed": int(seed),
            "n_rays_per_cell": int(n_rays_per_cell),
            "orientation": "both",
            "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "numpy_version": np.__version__,
            "generation_seconds": round(time.perf_counter() - t0, 2),
        }
        return cls(theta, phi, q, mean, count / float(n_rays_per_cell), count, metadata)

    # ---- files ---------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> pathlib.Path:
        """Writes ``path`` (.npz) and its JSON sidecar atomically.

        Both files are written to temporary files in the target folder and moved into place
        with ``os.replace``; on any failure nothing is left behind.

        Args:
            path: Target file; must end in ``.npz``. The sidecar is the same name in ``.json``.

        Returns:
            The path written.

        Raises:
            ValueError: for a path that does not end in ``.npz``.
            OSError: if the folder does not exist or cannot be written.
        """
        path = pathlib.Path(path)
        if path.suffix != ".npz":
            raise ValueError(f"RayShiftTable.save(): path must end in '.npz', got {str(path)!r}.")
        side = sidecar_path(path)
        n_t, n_p, n_q = self._q.shape
        arrays = {
            "theta_deg": self._theta,
            "phi_deg": self._phi,
            "quantiles": self._q,
            "mean_shift": self._mean,
            "efficiency": self._eff,
            "n_retroreflected": self._count,
            "format_version": np.array(FORMAT_VERSION),
        }
        if self.n_rays_per_cell is not None:
            arrays["n_rays_per_cell"] = np.array(self.n_rays_per_cell, dtype=np.int64)
        meta = {
            "format_version": FORMAT_VERSION,
            "description": (
                "airr corner-cube ray-shift tables: inverse CDF of |shift| (units of the cube edge c) "
                "at p_k = k/(n_q-1), mean |shift| and retro efficiency per (theta_deg, phi_deg) cell; "
                "theta is the internal incidence angle; both cell orientations of the sheet pooled. "
                "Conventions: airr.optics.corner_cube."
            ),
            **self.metadata,
            "arrays": {k: list(v.shape) for k, v in arrays.items()},
        }
        tmp_files: list[str] = []
        try:
            fd, tmp_npz = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
            tmp_files.append(tmp_npz)
            with os.fdopen(fd, "wb") as f:
                np.savez_compressed(f, **arrays)
            fd, tmp_json = tempfile.mkstemp(prefix=f".{side.name}.", suffix=".tmp", dir=side.parent)
            tmp_files.append(tmp_json)
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(_json_text(meta))
            mode = 0o666 & ~_umask()  # mkstemp makes 0600 files; give them the usual mode
            for tmp in tmp_files:
                os.chmod(tmp, mode)
            os.replace(tmp_npz, path)
            os.replace(tmp_json, side)
        finally:
            for tmp in tmp_files:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike | None = None) -> RayShiftTable:
        """Reads a table written by :meth:`save` (default: the bundled one).

        Args:
            path: The .npz file; ``None`` reads :func:`default_table_path`. Its JSON sidecar is
                read when present and must then agree with the arrays.

        Raises:
            FileNotFoundError: if the file does not exist (the message names the path).
            ValueError: if the file is not a readable table, lacks an array, holds arrays of
                the wrong shape or values, or disagrees with its sidecar (the message names the
                file and the problem).
        """
        path = pathlib.Path(path) if path is not None else default_table_path()
        api = "RayShiftTable.load()"
        if not path.is_file():
            hint = "" if path.exists() else (
                f" (regenerate it with `python -m airr.optics.tables`, or set ${_ENV_PATH})"
            )
            raise FileNotFoundError(f"{api}: no ray-shift table at '{path}'{hint}.")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:  # zipfile.BadZipFile, OSError, ValueError, EOFError, ...
            raise ValueError(f"{api}: '{path}' is not a readable .npz table: {exc}") from None
        missing = [k for k in _ARRAYS if k not in data]
        if missing:
            raise ValueError(f"{api}: '{path}' lacks the array(s) {', '.join(missing)}; has {sorted(data)}.")
        version = int(data["format_version"]) if "format_version" in data else FORMAT_VERSION
        if version != FORMAT_VERSION:
            raise ValueError(f"{api}: '{path}' has format_version {version}; this airr reads {FORMAT_VERSION}.")
        meta: dict[str, Any] = {}
        side = sidecar_path(path)
        if side.exists():
            try:
                meta = json.loads(side.read_text(encoding="utf-8"))
                if not isinstance(meta, dict):
                    raise ValueError("the top level is not an object")
            except Exception as exc:
                raise ValueError(f"{api}: sidecar '{side}' is not valid JSON metadata: {exc}") from None
            if meta.get("format_version", FORMAT_VERSION) != FORMAT_VERSION:
                raise ValueError(
                    f"{api}: sidecar '{side}' has format_version {meta.get('format_version')!r}; "
                    f"this airr reads {FORMAT_VERSION}."
                )
            for name, shape in (meta.get("arrays") or {}).items():
                if name in data and list(data[name].shape) != list(shape):
                    raise ValueError(
                        f"{api}: sidecar '{side}' says {name} has shape {tuple(shape)}, "
                        f"but '{path}' holds {data[name].shape}."
                    )
        for key in ("arrays", "description", "format_version"):
            meta.pop(key, None)
        if "n_rays_per_cell" in data:
            n_npz = int(data["n_rays_per_cell"])
            if meta.setdefault("n_rays_per_cell", n_npz) != n_npz:
                raise ValueError(
                    f"{api}: sidecar '{side}' says n_rays_per_cell is {meta['n_rays_per_cell']!r}, "
                    f"but '{path}' holds {n_npz}."
                )
        try:
            table = cls(*(data[k] for k in _ARRAYS), metadata=meta)
        except ValueError as exc:
            raise ValueError(f"{api}: '{path}': {str(exc).removeprefix('RayShiftTable(): ')}") from None
        n = table.n_rays_per_cell
        if n is not None and np.all(table.n_retroreflected >= 0):
            expected = table.n_retroreflected / float(n)
            if np.max(np.abs(expected - table.efficiency)) > 1e-12:
                raise ValueError(
                    f"{api}: '{path}': efficiency disagrees with n_retroreflected / n_rays_per_cell "
                    f"({n}) by up to {float(np.max(np.abs(expected - table.efficiency))):.3g}."
                )
        table.path = path
        return table

    # ---- NumPy interpolation -------------------------------------------------------------
    def _grid_coords(self, api: str, theta_deg, phi_deg):
        theta = np.asarray(theta_deg, dtype=np.float64)
        phi = np.asarray(phi_deg, dtype=np.float64)
        lo, hi = self._theta[0], self._theta[-1]
        bad = ~((theta >= lo - 1e-9) & (theta <= hi + 1e-9))
        if np.any(bad):
            raise ValueError(
                f"{api}: theta_deg must be within the table's range [{lo:g}, {hi:g}] degrees, "
                f"got {float(theta[bad].reshape(-1)[0])!r}."
            )
        if not np.all(np.isfinite(phi)):
            raise ValueError(f"{api}: phi_deg must be finite, got {float(phi[~np.isfinite(phi)].reshape(-1)[0])!r}.")
        n_t, n_p = self._theta.size, self._phi.size
        x = np.clip((theta - lo) / self._dtheta, 0.0, n_t - 1.0)
        i0 = np.minimum(np.floor(x), n_t - 2).astype(np.intp)
        wt = x - i0
        y = (phi - self._phi[0]) / self._dphi
        y = y - n_p * np.floor(y / n_p)
        j0 = np.minimum(np.floor(y), n_p - 1).astype(np.intp)
        wp = y - j0
        j1 = (j0 + 1) % n_p
        return i0, wt, j0, j1, wp

    def _bilinear(self, a: np.ndarray, i0, wt, j0, j1, wp) -> np.ndarray:
        return (1.0 - wt) * ((1.0 - wp) * a[i0, j0] + wp * a[i0, j1]) + wt * (
            (1.0 - wp) * a[i0 + 1, j0] + wp * a[i0 + 1, j1]
        )

    def sample(self, theta_deg, phi_deg, u) -> np.ndarray:
        """|shift| for uniform numbers u: the interpolated inverse CDF (NumPy).

        Args:
            theta_deg: Internal incidence angle(s), degrees, within the table's theta range.
            phi_deg: Azimuth(s), degrees, any finite value (periodic).
            u: Uniform number(s) in [0, 1].
            The three broadcast against each other.

        Returns:
            float64 array of the broadcast shape: |shift| in units of c.

        Raises:
            ValueError: theta_deg outside the table or NaN, non-finite phi_deg, u outside [0, 1].
        """
        api = "RayShiftTable.sample()"
        theta, phi, uu = np.broadcast_arrays(
            np.asarray(theta_deg, dtype=np.float64), np.asarray(phi_deg, dtype=np.float64),
            np.asarray(u, dtype=np.float64),
        )
        if not np.all((uu >= 0.0) & (uu <= 1.0)):
            raise ValueError(f"{api}: u must be in [0, 1], got {float(uu[~((uu >= 0) & (uu <= 1))].reshape(-1)[0])!r}.")
        i0, wt, j0, j1, wp = self._grid_coords(api, theta, phi)
        n_q = self._q.shape[2]
        x = uu * (n_q - 1)
        k0 = np.minimum(np.floor(x), n_q - 2).astype(np.intp)
        wu = x - k0

        def q(i, j):
            return (1.0 - wu) * self._q[i, j, k0] + wu * self._q[i, j, k0 + 1]

        return (1.0 - wt) * ((1.0 - wp) * q(i0, j0) + wp * q(i0, j1)) + wt * (
            (1.0 - wp) * q(i0 + 1, j0) + wp * q(i0 + 1, j1)
        )

    def efficiency_at(self, theta_deg, phi_deg) -> np.ndarray:
        """Retro efficiency, bilinear in (theta, periodic phi) (NumPy).

        Args:
            theta_deg: Internal incidence angle(s), degrees, within the table's theta range.
            phi_deg: Azimuth(s), degrees.

        Returns:
            float64 array of the broadcast shape, in [0, 1].

        Raises:
            ValueError: theta_deg outside the table or NaN, non-finite phi_deg.
        """
        theta, phi = np.broadcast_arrays(np.asarray(theta_deg, float), np.asarray(phi_deg, float))
        return self._bilinear(self._eff, *self._grid_coords("RayShiftTable.efficiency_at()", theta, phi))

    def mean_shift_at(self, theta_deg, phi_deg) -> np.ndarray:
        """Mean |shift| (units of c), bilinear in (theta, periodic phi) (NumPy).

        Same arguments and errors as :meth:`efficiency_at`.
        """
        theta, phi = np.broadcast_arrays(np.asarray(theta_deg, float), np.asarray(phi_deg, float))
        return self._bilinear(self._mean, *self._grid_coords("RayShiftTable.mean_shift_at()", theta, phi))

    # ---- Dr.Jit interpolation ------------------------------------------------------------
    def _drjit_arrays(self):
        """Flat ``mi.Float`` copies of the tables, made once per Mitsuba variant."""
        from airr.optics._mitsuba import mitsuba_in_variant

        mi, variant = mitsuba_in_variant("airr.optics.RayShiftTable")
        cached = self._dr_cache.get(variant)
        if cached is None:
            import drjit as dr

            cached = (
                mi.Float(self._q.reshape(-1).astype(np.float32)),
                mi.Float(self._eff.reshape(-1).astype(np.float32)),
                mi.Float(self._mean.reshape(-1).astype(np.float32)),
            )
            dr.eval(*cached)
            self._dr_cache[variant] = cached
        return cached

    def _drjit_coords(self, theta_deg, phi_deg):
        import drjit as dr
        import mitsuba as mi

        n_t, n_p = self._theta.size, self._phi.size
        theta = _as_drjit_float(theta_deg)
        phi = _as_drjit_float(phi_deg)
        x = dr.clip((theta - float(self._theta[0])) * (1.0 / self._dtheta), 0.0, n_t - 1.0)
        i0 = dr.minimum(dr.floor(x), n_t - 2.0)
        wt = x - i0
        y = (phi - float(self._phi[0])) * (1.0 / self._dphi)
        y = y - n_p * dr.floor(y * (1.0 / n_p))
        j0 = dr.clip(dr.floor(y), 0.0, n_p - 1.0)
        wp = dr.clip(y - j0, 0.0, 1.0)
        i0 = mi.UInt32(i0)
        j0 = mi.UInt32(j0)
        j1 = dr.select(j0 + 1 >= n_p, 0, j0 + 1)
        return i0, wt, j0, j1, wp

    def _bilinear_drjit(self, flat, i0, wt, j0, j1, wp, n_p: int):
        import drjit as dr
        import mitsuba as mi

        def g(i, j):
            return dr.gather(mi.Float, flat, i * n_p + j)

        return dr.lerp(
            dr.lerp(g(i0, j0), g(i0, j1), wp),
            dr.lerp(g(i0 + 1, j0), g(i0 + 1, j1), wp),
            wt,
        )

    def sample_drjit(self, theta_deg, phi_deg, u):
        """Dr.Jit version of :meth:`sample`, for use inside the renderer's kernels.

        The same interpolation as :meth:`sample`, on flat ``mi.Float`` copies of the table that
        are made once and cached on the instance; new input values reuse the compiled kernel.
        Kernels cannot raise, so theta is **clamped** to the table's range and u to [0, 1]
        instead. Inputs may be AD variables: they are detached, the result carries no gradient
        (differentiate through the scale c that multiplies it). Python numbers are made
        opaque, so a new scalar value does not compile a new kernel either. Works inside
        symbolic loops (the tables are gathered from evaluated arrays).

        Args:
            theta_deg: ``mi.Float``, internal incidence angle, degrees.
            phi_deg: ``mi.Float``, azimuth, degrees (periodic).
            u: ``mi.Float``, uniform numbers in [0, 1].

        Returns:
            ``mi.Float``: |shift| in units of c (single precision).
        """
        import drjit as dr
        import mitsuba as mi

        flat_q, _, _ = self._drjit_arrays()
        n_p, n_q = self._phi.size, self._q.shape[2]
        i0, wt, j0, j1, wp = self._drjit_coords(theta_deg, phi_deg)
        x = dr.clip(_as_drjit_float(u), 0.0, 1.0) * (n_q - 1.0)
        k0f = dr.minimum(dr.floor(x), n_q - 2.0)
        wu = x - k0f
        k0 = mi.UInt32(k0f)

        def q(i, j):
            base = (i * n_p + j) * n_q + k0
            return dr.lerp(dr.gather(mi.Float, flat_q, base), dr.gather(mi.Float, flat_q, base + 1), wu)

        return dr.lerp(dr.lerp(q(i0, j0), q(i0, j1), wp), dr.lerp(q(i0 + 1, j0), q(i0 + 1, j1), wp), wt)

    def efficiency_drjit(self, theta_deg, phi_deg):
        """Dr.Jit version of :meth:`efficiency_at` (theta clamped to the table; no gradient).

        Args:
            theta_deg: ``mi.Float``, internal incidence angle, degrees.
            phi_deg: ``mi.Float``, azimuth, degrees.

        Returns:
            ``mi.Float``: retro efficiency in [0, 1].
        """
        _, flat_eff, _ = self._drjit_arrays()
        return self._bilinear_drjit(flat_eff, *self._drjit_coords(theta_deg, phi_deg), self._phi.size)

    def mean_shift_drjit(self, theta_deg, phi_deg):
        """Dr.Jit version of :meth:`mean_shift_at` (theta clamped to the table; no gradient).

        Returns:
            ``mi.Float``: mean |shift| in units of c.
        """
        _, _, flat_mean = self._drjit_arrays()
        return self._bilinear_drjit(flat_mean, *self._drjit_coords(theta_deg, phi_deg), self._phi.size)
