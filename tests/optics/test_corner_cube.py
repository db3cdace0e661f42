"""Corner-cube ray simulation: known answers, geometry, symmetry, bad input."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import stats

from airr.optics import RayShiftResult, incident_direction, simulate_ray_shift
from airr.optics.corner_cube import APERTURE_CENTRE, E1, E2, SHEET_NORMAL, _trace_cell

SQRT3 = math.sqrt(3.0)
MAX_SHIFT_NORMAL = 2.0 * math.sqrt(2.0) / 3.0
# 2 x mean distance from the centre of a regular hexagon of circumradius sqrt(2)/3
MEAN_SHIFT_NORMAL = MAX_SHIFT_NORMAL * (1.0 / 3.0 + math.log(3.0) / 4.0)


# ---- helpers: the exact effective aperture, independent of the bounce tracer ---------------
def _triangle_2d() -> np.ndarray:
    """The aperture triangle's vertices in (e1, e2) relative to its centre, shape (3, 2)."""
    return (np.eye(3) - APERTURE_CENTRE) @ np.stack([E1, E2], axis=1)


def _clip(poly: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: the part of a convex polygon left of the directed line a -> b."""
    out = []
    side = lambda p: (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])  # noqa: E731
    for k in range(len(poly)):
        p, q = poly[k], poly[(k + 1) % len(poly)]
        sp, sq = side(p), side(q)
        if sp >= 0:
            out.append(p)
        if sp * sq < 0:
            out.append(p + (q - p) * sp / (sp - sq))
    return np.array(out).reshape(-1, 2)


def _area(poly: np.ndarray) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def exact_efficiency(theta_deg: float, phi_deg: float) -> float:
    """Area of T n (s - T) over the area of T, s = (2/sqrt3) tan(theta) (cos phi, sin phi).

    A ray entering at r retroreflects iff its unfolded line leaves the octahedron through
    the face opposite the aperture, i.e. iff its exit point s - r lies in the triangle.
    """
    tri = _triangle_2d()
    e, f = tri[1] - tri[0], tri[2] - tri[0]
    if e[0] * f[1] - e[1] * f[0] < 0:
        tri = tri[::-1]
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    s = 2.0 / SQRT3 * math.tan(t) * np.array([math.cos(p), math.sin(p)])
    other = s - tri  # point reflection keeps the orientation (a rotation by 180 degrees)
    poly = tri.copy()
    for k in range(3):
        poly = _clip(poly, other[k], other[(k + 1) % 3])
        if len(poly) == 0:
            return 0.0
    return _area(poly) / _area(tri)


def _binomial_tol(p: float, n: int, z: float = 4.5) -> float:
    return z * math.sqrt(max(p * (1 - p), 1e-12) / n) + 1e-12


# ---- frame ------------------------------------------------------------------------------
def test_sheet_frame_is_right_handed_and_points_as_documented():
    frame = np.stack([E1, E2, SHEET_NORMAL])
    np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(np.cross(SHEET_NORMAL, E1), E2, atol=1e-15)
    # e1 points from the triangle centre toward the vertex (1, 0, 0)
    to_vertex = np.array([1.0, 0.0, 0.0]) - APERTURE_CENTRE
    np.testing.assert_allclose(E1, to_vertex / np.linalg.norm(to_vertex), atol=1e-15)
    np.testing.assert_allclose(incident_direction(0.0, 123.0), SHEET_NORMAL, atol=1e-15)
    om = incident_direction(30.0, 90.0)
    np.testing.assert_allclose(om, math.cos(math.pi / 6) * SHEET_NORMAL + 0.5 * E2, atol=1e-15)


# ---- normal incidence: the known answers -------------------------------------------
@pytest.fixture(scope="module")
def normal() -> RayShiftResult:
    return simulate_ray_shift(0.0, 0.0, n_rays=1_000_000, seed=0)


def test_normal_incidence_efficiency_is_two_thirds(normal):
    assert abs(normal.efficiency - 2.0 / 3.0) < 0.005
    # and much tighter than the issue asks: 4.5 binomial standard errors (0.0021)
    assert abs(normal.efficiency - 2.0 / 3.0) < _binomial_tol(2 / 3, normal.n_rays)
    assert normal.reflection_counts.tolist()[:2] == [0, 0]  # every lost ray made two reflections
    assert normal.reflection_counts.sum() == normal.n_rays


def test_normal_incidence_shift_is_twice_the_radius(normal):
    r = np.linalg.norm(normal.entry_points, axis=1)
    np.testing.assert_allclose(normal.shift_magnitudes, 2.0 * r, rtol=0, atol=1e-12)
    # point symmetry about the apex projection: exit = -entry
    np.testing.assert_allclose(normal.shifts, -2.0 * normal.entry_points, rtol=0, atol=1e-12)


def test_normal_incidence_max_and_mean_shift(normal):
    s = normal.shift_magnitudes
    assert s.max() <= MAX_SHIFT_NORMAL + 1e-12
    # P(|shift| > max - 0.005) ~ 1e-4 here: ~70 of the 667k rays
    assert s.max() >= MAX_SHIFT_NORMAL - 0.005
    # 5 standard errors of the mean (std of |shift| ~ 0.204): 0.0013
    assert abs(s.mean() - 0.573) < 0.0015
    assert abs(s.mean() - MEAN_SHIFT_NORMAL) < 5 * s.std() / math.sqrt(s.size)


def test_normal_incidence_return_is_exactly_reversed(normal):
    np.testing.assert_allclose(normal.exit_directions, np.broadcast_to(SHEET_NORMAL, (normal.n_retroreflected, 3)),
                               rtol=0, atol=1e-6)


def test_normal_incidence_retro_region_is_the_central_hexagon(normal):
    # The hexagon of side sqrt(2)/3 whose corners trisect the triangle's edges: its edge normals
    # point at k * 60 degrees from e1 and its inradius is the triangle's, sqrt(2)/(2 sqrt(3)).
    inradius = math.sqrt(2.0) / (2.0 * SQRT3)
    normals = np.stack([np.cos(np.radians(np.arange(6) * 60.0)), np.sin(np.radians(np.arange(6) * 60.0))], axis=1)
    assert np.all(normal.entry_points @ normals.T <= inradius + 1e-12)
    # and it fills the hexagon: its area is 2/3 of the triangle's (checked above), here by
    # the fraction of retroreflected rays inside the inscribed circle, pi/(2 sqrt(3)) of them
    inside = np.mean(np.linalg.norm(normal.entry_points, axis=1) <= inradius)
    assert abs(inside - math.pi / (2.0 * SQRT3)) < 0.003


# ---- oblique incidence: geometry ------------------------------------------------------------
@pytest.mark.parametrize(
    "theta_deg,phi_deg,orientation",
    [(t, p, o) for t, p in [(10.0, 0.0), (25.0, 37.0), (33.0, 200.0)] for o in ("up", "down", "both")]
    # past 35.3 deg only one of the two cells retroreflects at a given azimuth
    + [(47.0, -8.0, "up"), (47.0, 172.0, "down"), (41.0, 130.0, "both")],
)
def test_shift_is_the_point_reflection_through_the_apex(theta_deg, phi_deg, orientation):
    res = simulate_ray_shift(theta_deg, phi_deg, n_rays=40_000, seed=1, orientation=orientation)
    assert res.n_retroreflected > 0
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    s = 2.0 / SQRT3 * math.tan(t) * np.array([math.cos(p), math.sin(p)])
    np.testing.assert_allclose(res.shifts, s - 2.0 * res.entry_points, rtol=0, atol=1e-11)
    omega = incident_direction(theta_deg, phi_deg)
    np.testing.assert_allclose(res.exit_directions, np.broadcast_to(omega, res.exit_directions.shape),
                               rtol=0, atol=1e-6)
    # the exit point lies in the ray's own aperture triangle
    exit_ = res.entry_points + res.shifts
    if orientation == "up":
        tri = _triangle_2d()
        for k in range(3):
            a, b, c = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
            edge = b - a
            normal = np.array([-edge[1], edge[0]])
            inside = np.sign(np.dot(c - a, normal))
            assert np.all(inside * ((exit_ - a) @ normal) >= -1e-12)


@pytest.mark.parametrize("theta_deg,phi_deg", [(0.0, 0.0), (12.0, 7.0), (30.0, 0.0), (30.0, 60.0),
                                               (36.0, 150.0), (45.0, 0.0), (53.0, 0.0), (20.0, 95.0)])
def test_efficiency_matches_the_exact_effective_aperture(theta_deg, phi_deg):
    n = 200_000
    res = simulate_ray_shift(theta_deg, phi_deg, n_rays=n, seed=2)
    exact = exact_efficiency(theta_deg, phi_deg)
    assert abs(res.efficiency - exact) <= _binomial_tol(exact, n), (res.efficiency, exact)


def test_each_ray_is_classified_as_the_unfolded_octahedron_says():
    # Unfolding the three mirrors turns the cell into the octahedron |x|+|y|+|z| <= 1; a ray
    # retroreflects iff its straight line leaves through the face opposite the aperture.
    rng = np.random.default_rng(3)
    for theta_deg, phi_deg in [(0.0, 0.0), (20.0, 10.0), (33.0, 170.0), (44.0, 0.0)]:
        d = -incident_direction(theta_deg, phi_deg)
        entry, exit_, dirs, n_refl = _trace_cell(rng.random((20_000, 2)), d)
        p = np.stack(entry, axis=1)
        x_out = p - 2.0 * d / d.sum()  # where the line meets the opposite face's plane
        retro_exact = np.all(x_out <= 0.0, axis=1)
        margin = np.min(np.abs(x_out), axis=1) > 1e-9  # leave out rays grazing an edge
        assert np.array_equal((n_refl == 3)[margin], retro_exact[margin])
        # every path ends on the aperture plane, moving out of the cell
        np.testing.assert_allclose(np.stack(exit_, axis=1).sum(axis=1), 1.0, atol=1e-12)
        assert np.all(np.stack(dirs, axis=1).sum(axis=1) > 0)


# ---- trends and symmetry ------------------------------------------------------------------
def test_efficiency_falls_with_incidence_angle():
    n = 100_000
    for phi in (0.0, 15.0, 30.0):
        eff = [simulate_ray_shift(t, phi, n, seed=4, orientation="both").efficiency for t in range(0, 51, 10)]
        assert eff[0] == pytest.approx(2 / 3, abs=0.01)
        for a, b in zip(eff, eff[1:]):
            assert b < a - 5 * math.sqrt(a * (1 - a) / n) or a == b == 0.0, (phi, eff)
    # beyond the cut-off (39.2 deg at phi = 30) nothing retroreflects
    assert simulate_ray_shift(41.0, 30.0, 50_000, orientation="both").efficiency == 0.0


@pytest.mark.slow
def test_single_cell_has_120_degree_symmetry_and_the_sheet_60_degree_periodicity():
    n = 200_000
    theta = 30.0
    eff = lambda phi, o="up": simulate_ray_shift(theta, phi, n, seed=6, orientation=o)  # noqa: E731
    tol = _binomial_tol(0.3, n) * math.sqrt(2)
    for phi in (0.0, 17.0, 40.0):
        # one cell: rotations by 120 degrees and the mirror phi -> -phi
        assert abs(eff(phi).efficiency - eff(phi + 120.0).efficiency) < tol
        assert abs(eff(phi).efficiency - eff(-phi).efficiency) < tol
        # the sheet (both cell orientations): 60 degrees, efficiency and |shift| distribution
        a, b = eff(phi, "both"), eff(phi + 60.0, "both")
        assert abs(a.efficiency - b.efficiency) < tol
        assert stats.ks_2samp(a.shift_magnitudes, b.shift_magnitudes).pvalue > 1e-3
    # ... but one cell alone is not 60-degree periodic: toward a vertex vs toward an edge
    assert eff(0.0).efficiency - eff(60.0).efficiency > 0.05
    np.testing.assert_allclose(
        [eff(0.0).efficiency, eff(60.0).efficiency],
        [exact_efficiency(theta, 0.0), exact_efficiency(theta, 60.0)],
        atol=tol,
    )


def test_down_cell_is_the_up_cell_turned_by_half_a_turn():
    up = simulate_ray_shift(28.0, 190.0, 30_000, seed=8, orientation="up")
    down = simulate_ray_shift(28.0, 10.0, 30_000, seed=8, orientation="down")
    np.testing.assert_allclose(down.shifts, -up.shifts, atol=1e-15)
    np.testing.assert_allclose(down.entry_points, -up.entry_points, atol=1e-15)
    both = simulate_ray_shift(28.0, 10.0, 30_001, seed=8, orientation="both")
    assert both.n_rays == 30_001


# ---- the result object and reproducibility ------------------------------------------------
def test_result_shapes_and_reproducibility():
    a = simulate_ray_shift(20.0, 5.0, n_rays=10_000, seed=11)
    b = simulate_ray_shift(20.0, 5.0, n_rays=10_000, seed=11)
    c = simulate_ray_shift(20.0, 5.0, n_rays=10_000, seed=12)
    n = a.n_retroreflected
    assert a.shifts.shape == (n, 2) and a.entry_points.shape == (n, 2) and a.exit_directions.shape == (n, 3)
    assert a.efficiency == n / 10_000 and a.n_rays == 10_000
    assert (a.theta_deg, a.phi_deg, a.orientation) == (20.0, 5.0, "up")
    assert a.reflection_counts.sum() == 10_000 and a.reflection_counts[3] == n
    np.testing.assert_array_equal(a.shifts, b.shifts)
    assert not np.array_equal(a.entry_points[:100], c.entry_points[:100])
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.efficiency = 1.0  # type: ignore[misc]


# ---- bad input ----------------------------------------------------------------------------
@pytest.mark.parametrize("theta", [90.0, 95.0, -1.0, float("nan"), float("inf")])
def test_bad_theta_is_refused(theta):
    with pytest.raises(ValueError, match=r"simulate_ray_shift\(\): theta_deg must be in \[0, 90\) degrees, got"):
        simulate_ray_shift(theta, n_rays=10)


def test_bad_phi_n_rays_orientation_are_refused():
    with pytest.raises(ValueError, match=r"simulate_ray_shift\(\): theta_deg must be a number .* got 'abc'"):
        simulate_ray_shift("abc", n_rays=10)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"phi_deg must be a finite number of degrees, got nan"):
        simulate_ray_shift(10.0, float("nan"), n_rays=10)
    for n in (0, -5, 1.5, True):
        with pytest.raises(ValueError, match=rf"simulate_ray_shift\(\): n_rays={n!r} must be an integer >= 1$"):
            simulate_ray_shift(10.0, n_rays=n)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"orientation must be one of 'up', 'down', 'both', got 'left'"):
        simulate_ray_shift(10.0, n_rays=10, orientation="left")
    with pytest.raises(ValueError, match=r"incident_direction\(\): theta_deg must be in \[0, 90\)"):
        incident_direction(90.0)
