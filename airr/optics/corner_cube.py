"""Ray simulation of one triangular corner-cube cell (the source of the ray-shift tables).

Conventions (used by :mod:`airr.optics.ray_shift_table` and the renderer; docs/design-notes.md, section 2):

* **Cube.** Cube edge c = 1 (every length here is in units of c). The apex is at the origin,
  the three mirror faces lie on the coordinate planes x = 0, y = 0, z = 0 (the cell is
  x, y, z >= 0) and the aperture is the triangle on the plane x + y + z = 1 with vertices
  (1, 0, 0), (0, 1, 0), (0, 0, 1) (side sqrt(2)). The cell is the tetrahedron bounded by these
  four planes.
* **Sheet normal.** n = (1, 1, 1)/sqrt(3), pointing out of the cube toward the viewer. The
  apex projects onto the aperture at its centre (1, 1, 1)/3.
* **Sheet-plane frame.** e1 = (2, -1, -1)/sqrt(6) (from the triangle centre toward the vertex
  (1, 0, 0)), e2 = n x e1 = (0, 1, -1)/sqrt(2). The azimuth phi is measured from e1 toward e2.
  2-D points and shifts are (e1, e2) components, relative to the triangle centre.
* **Directions.** The internal incidence angle theta (inside the prism, relative to n) and the
  azimuth phi give the direction toward where the light comes from,
  omega = cos(theta) n + sin(theta) (cos(phi) e1 + sin(phi) e2); the ray propagates along
  d = -omega into the cube.
* **Shift.** Exit point minus entry point on the aperture plane, in (e1, e2), units of c.
* **Cell orientations.** A retroreflector sheet tiles the plane with triangular cells in two
  orientations: the ``"up"`` cell above and the ``"down"`` cell, the same cube rotated by
  180 degrees about n through the aperture centre. One cell alone has the symmetry of its
  triangle (120-degree periodicity in phi and the mirror phi -> -phi); the two together have
  a 60-degree periodicity. ``orientation="both"`` pools equal numbers of rays from the two
  cells: that is what the sheet (and the ray-shift tables) see.

Tracing (per ray, vectorised): the ray enters the aperture at a uniformly distributed point,
then repeatedly goes to the nearest plane ahead of it. A mirror face flips that component of
the direction; the aperture plane ends the path. The cell is convex, so the nearest plane
ahead is always hit inside its face, and a face is never hit twice (a reflection turns the
direction component toward that face positive for good): a path has at most three
reflections. A ray is *retroreflected* when it reflects exactly once off each of the three
faces (then it leaves through the aperture of its own cell, exactly reversed); otherwise it
is lost (it leaves after one or two reflections, into the neighbouring cells or as stray
light). For a retroreflected ray the exit point is the point reflection of the incident line
through the apex, so shift = -2 r + (2/sqrt(3)) tan(theta) (cos phi, sin phi), with r the entry
point relative to the centre: |shift| = 2 |r| at normal incidence, where the retroreflecting
region is the central regular hexagon, 2/3 of the triangle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from airr._validate import number

__all__ = [
    "APERTURE_CENTRE",
    "E1",
    "E2",
    "SHEET_NORMAL",
    "RayShiftResult",
    "incident_direction",
    "simulate_ray_shift",
    "simulate_shift_magnitudes",
]

SHEET_NORMAL = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
"""n, shape (3,): the sheet normal, out of the cube toward the viewer."""
E1 = np.array([2.0, -1.0, -1.0]) / math.sqrt(6.0)
"""e1, shape (3,): first sheet-plane axis, from the aperture centre toward (1, 0, 0)."""
E2 = np.array([0.0, 1.0, -1.0]) / math.sqrt(2.0)
"""e2 = n x e1, shape (3,): second sheet-plane axis."""
APERTURE_CENTRE = np.array([1.0, 1.0, 1.0]) / 3.0
"""Shape (3,), units of c: centre of the aperture triangle (the projection of the apex)."""

_VERTICES = np.eye(3)
_ORIENTATIONS = ("up", "down", "both")
# Rays are traced in chunks of this many so that the working set stays in the CPU caches.
_CHUNK = 1 << 14


@dataclass(frozen=True)
class RayShiftResult:
    """Outcome of :func:`simulate_ray_shift`; one row per *retroreflected* ray.

    Attributes:
        theta_deg: Internal incidence angle, degrees.
        phi_deg: Azimuth in the sheet frame, degrees.
        n_rays: Number of rays that entered the aperture triangle(s).
        orientation: ``"up"``, ``"down"`` or ``"both"`` (see the module docstring).
        shifts: Shape (N, 2), units of c: exit minus entry point in (e1, e2).
        entry_points: Shape (N, 2), units of c: entry point in (e1, e2), relative to the
            centre of the ray's own aperture triangle (the apex projection).
        exit_directions: Shape (N, 3), unit vectors in the cube frame (x, y, z): propagation
            direction of the returning ray (the exact retro direction is omega).
        efficiency: Retroreflected fraction N / n_rays of the rays entering the aperture.
        reflection_counts: Shape (4,), int: how many rays made 0, 1, 2, 3 reflections.
    """

    theta_deg: float
    phi_deg: float
    n_rays: int
    orientation: str
    shifts: np.ndarray = field(repr=False)
    entry_points: np.ndarray = field(repr=False)
    exit_directions: np.ndarray = field(repr=False)
    efficiency: float
    reflection_counts: np.ndarray = field(repr=False)

    @property
    def n_retroreflected(self) -> int:
        """Number N of retroreflected rays."""
        return int(self.shifts.shape[0])

    @property
    def shift_magnitudes(self) -> np.ndarray:
        """|shift|, shape (N,), units of c."""
        return np.hypot(self.shifts[:, 0], self.shifts[:, 1])

    @property
    def efficiency_std_error(self) -> float:
        """Binomial standard error of :attr:`efficiency`."""
        p = self.efficiency
        return math.sqrt(max(p * (1.0 - p), 0.0) / self.n_rays)


def _check_angles(api: str, theta_deg: float, phi_deg: float) -> tuple[float, float]:
    try:
        theta = float(theta_deg)
    except (TypeError, ValueError):
        raise ValueError(f"{api}: theta_deg must be a number in [0, 90) degrees, got {theta_deg!r}.") from None
    if not (0.0 <= theta < 90.0):  # also refuses NaN
        raise ValueError(f"{api}: theta_deg must be in [0, 90) degrees, got {theta_deg!r}.")
    try:
        phi = float(phi_deg)
    except (TypeError, ValueError):
        raise ValueError(f"{api}: phi_deg must be a finite number of degrees, got {phi_deg!r}.") from None
    if not math.isfinite(phi):
        raise ValueError(f"{api}: phi_deg must be a finite number of degrees, got {phi_deg!r}.")
    return theta, phi


def incident_direction(theta_deg: float, phi_deg: float = 0.0) -> np.ndarray:
    """omega: the unit vector toward where the light comes from, in the cube frame.

    Args:
        theta_deg: Internal incidence angle relative to n, degrees, in [0, 90).
        phi_deg: Azimuth from e1 toward e2, degrees.

    Returns:
        Shape (3,) unit vector; the ray propagates along -omega.

    Raises:
        ValueError: for theta_deg outside [0, 90) or NaN, or a non-finite phi_deg.
    """
    theta, phi = _check_angles("airr.optics.incident_direction()", theta_deg, phi_deg)
    t, p = math.radians(theta), math.radians(phi)
    return math.cos(t) * SHEET_NORMAL + math.sin(t) * (math.cos(p) * E1 + math.sin(p) * E2)


def _trace_cell(u: np.ndarray, d0: np.ndarray):
    """Traces rays through the up cell (see the module docstring for the rules).

    Args:
        u: Shape (M, 2) uniform numbers in [0, 1), mapped to entry points in the triangle.
        d0: Shape (3,), the common propagation direction (into the cube).

    Returns:
        (entry, exit, direction, n_reflections): entry, exit and direction are tuples of
        three (M,) arrays (x, y, z components); exit and direction are taken where the
        path met the aperture plane again; n_reflections is (M,) int8.
    """
    a, b = u[:, 0], u[:, 1]
    fold = a + b > 1.0
    a = np.where(fold, 1.0 - a, a)
    b = np.where(fold, 1.0 - b, b)
    # P = V0 + a (V1 - V0) + b (V2 - V0) with V0 = (1,0,0), V1 = (0,1,0), V2 = (0,0,1)
    entry = (1.0 - a - b, a, b)
    x, y, z = (c.copy() for c in entry)
    m = x.size
    dx, dy, dz = (np.full(m, c) for c in d0)
    n_refl = np.zeros(m, dtype=np.int8)
    active = np.ones(m, dtype=bool)
    # Every ray takes a step per pass (rays already out stand still): at most three
    # reflections, then the aperture, so four passes end every path.
    for _ in range(4):
        with np.errstate(divide="ignore", invalid="ignore"):
            # distance to each plane ahead; inf where the ray moves away from it
            tx = np.where(dx < 0.0, -x / dx, np.inf)
            ty = np.where(dy < 0.0, -y / dy, np.inf)
            tz = np.where(dz < 0.0, -z / dz, np.inf)
            s = dx + dy + dz
            t_ap = np.where(s > 0.0, (1.0 - x - y - z) / s, np.inf)
        t_face = np.minimum(np.minimum(tx, ty), tz)
        hit = (t_face < t_ap) & active  # the nearest plane ahead is a mirror face
        t = np.where(hit, t_face, np.where(active, t_ap, 0.0))
        x += t * dx
        y += t * dy
        z += t * dz
        fx = hit & (tx == t_face)
        fy = hit & (ty == t_face) & ~fx
        fz = hit & ~fx & ~fy
        # land exactly on the face and flip the direction component normal to it
        x[fx] = 0.0
        y[fy] = 0.0
        z[fz] = 0.0
        dx[fx] *= -1.0
        dy[fy] *= -1.0
        dz[fz] *= -1.0
        n_refl += hit
        active = hit
        if not active.any():
            break
    if active.any():  # cannot happen (see the module docstring); refuse silent garbage
        raise RuntimeError("airr.optics.simulate_ray_shift(): a ray path did not end in 4 steps.")
    return entry, (x, y, z), (dx, dy, dz), n_refl


def _rotate_half_turn(v: np.ndarray) -> np.ndarray:
    """Rotates 3-vectors (..., 3) by 180 degrees about n: v -> 2 (v.n) n - v."""
    return 2.0 * (v @ SHEET_NORMAL)[..., None] * SHEET_NORMAL - v


def _simulate_cell(theta: float, phi: float, n: int, rng: np.random.Generator, want_vectors: bool):
    """Traces n rays through the up cell in chunks; returns the retro subset.

    Returns:
        (shifts (N, 2), entry_2d (N, 2), exit_dirs (N, 3), counts (4,)); the vector arrays are
        None unless want_vectors, in which case only |shift| (N,) is returned in shifts.
    """
    t, p = math.radians(theta), math.radians(phi)
    omega = math.cos(t) * SHEET_NORMAL + math.sin(t) * (math.cos(p) * E1 + math.sin(p) * E2)
    d0 = -omega
    basis = np.stack([E1, E2], axis=1)  # (3, 2)
    shifts, entries, dirs = [], [], []
    counts = np.zeros(4, dtype=np.int64)
    for start in range(0, n, _CHUNK):
        m = min(_CHUNK, n - start)
        entry, exit_, exit_dirs, n_refl = _trace_cell(rng.random((m, 2)), d0)
        counts += np.bincount(n_refl, minlength=4)[:4]
        retro = n_refl == 3
        delta = np.stack([e[retro] - p[retro] for e, p in zip(exit_, entry)], axis=1)  # (N, 3)
        s2 = delta @ basis
        if want_vectors:
            shifts.append(s2)
            entries.append((np.stack([p[retro] for p in entry], axis=1) - APERTURE_CENTRE) @ basis)
            dirs.append(np.stack([d[retro] for d in exit_dirs], axis=1))
        else:
            shifts.append(np.hypot(s2[:, 0], s2[:, 1]))
    cat = lambda xs, k: np.concatenate(xs) if xs else np.empty((0, k) if k else (0,))  # noqa: E731
    if want_vectors:
        return cat(shifts, 2), cat(entries, 2), cat(dirs, 3), counts
    return cat(shifts, 0), None, None, counts


def _check_orientation(api: str, orientation: str) -> str:
    if orientation not in _ORIENTATIONS:
        raise ValueError(
            f"{api}: orientation must be one of {', '.join(map(repr, _ORIENTATIONS))}, got {orientation!r}."
        )
    return orientation


def simulate_ray_shift(
    theta_deg: float,
    phi_deg: float = 0.0,
    n_rays: int = 1_000_000,
    seed: int | None = 0,
    *,
    orientation: str = "up",
) -> RayShiftResult:
    """Traces rays through a corner-cube cell and returns the retroreflected ones.

    Frames, the meaning of theta/phi and of the shift: see the module docstring.

    Args:
        theta_deg: Internal incidence angle (inside the prism, relative to n), degrees,
            in [0, 90).
        phi_deg: Azimuth of the incident direction, from e1 toward e2, degrees.
        n_rays: Number of rays entering the aperture, uniformly distributed over it.
        seed: Seed of the ``numpy.random.Generator`` drawing the entry points.
        orientation: ``"up"`` (the cell as defined above), ``"down"`` (rotated 180 degrees
            about n) or ``"both"`` (half the rays in each, as a sheet sees them). Results
            of the down cell are expressed in the sheet frame (e1, e2, and the cube frame
            of the up cell for directions).

    Returns:
        A :class:`RayShiftResult` with one row per retroreflected ray.

    Raises:
        ValueError: theta_deg outside [0, 90) or NaN, non-finite phi_deg, n_rays not a
            positive integer, or an unknown orientation.
    """
    api = "airr.optics.simulate_ray_shift()"
    theta, phi = _check_angles(api, theta_deg, phi_deg)
    n = number(f"{api}: n_rays", n_rays, integer=True, ge=1)
    _check_orientation(api, orientation)
    rng = np.random.default_rng(seed)

    parts = []
    if orientation in ("up", "both"):
        n_up = n if orientation == "up" else n - n // 2
        parts.append(("up", _simulate_cell(theta, phi, n_up, rng, True)))
    if orientation in ("down", "both"):
        n_down = n if orientation == "down" else n // 2
        if n_down:
            # the down cell seen at phi is the up cell seen at phi + 180, turned back by 180
            s, e, dirs, c = _simulate_cell(theta, phi + 180.0, n_down, rng, True)
            parts.append(("down", (-s, -e, _rotate_half_turn(dirs), c)))
    shifts = np.concatenate([p[1][0] for p in parts])
    entry = np.concatenate([p[1][1] for p in parts])
    dirs = np.concatenate([p[1][2] for p in parts])
    counts = sum(p[1][3] for p in parts)
    return RayShiftResult(
        theta_deg=theta,
        phi_deg=phi,
        n_rays=n,
        orientation=orientation,
        shifts=shifts,
        entry_points=entry,
        exit_directions=dirs,
        efficiency=float(shifts.shape[0]) / n,
        reflection_counts=counts,
    )


def simulate_shift_magnitudes(
    theta_deg: float,
    phi_deg: float,
    n_rays: int,
    rng: np.random.Generator,
    orientation: str = "both",
) -> tuple[np.ndarray, int]:
    """|shift| of the retroreflected rays only (the lean path the tables use).

    Args:
        theta_deg: Internal incidence angle, degrees, in [0, 90).
        phi_deg: Azimuth, degrees.
        n_rays: Rays entering the aperture (split evenly for ``"both"``).
        rng: The generator to draw entry points from.
        orientation: ``"up"``, ``"down"`` or ``"both"``.

    Returns:
        (|shift| of shape (N,) in units of c, n_rays); efficiency = N / n_rays.
    """
    api = "airr.optics.simulate_shift_magnitudes()"
    theta, phi = _check_angles(api, theta_deg, phi_deg)
    n = number(f"{api}: n_rays", n_rays, integer=True, ge=1)
    _check_orientation(api, orientation)
    out = []
    if orientation in ("up", "both"):
        out.append(_simulate_cell(theta, phi, n if orientation == "up" else n - n // 2, rng, False)[0])
    if orientation in ("down", "both"):
        n_down = n if orientation == "down" else n // 2
        if n_down:
            out.append(_simulate_cell(theta, phi + 180.0, n_down, rng, False)[0])
    return np.concatenate(out), n
