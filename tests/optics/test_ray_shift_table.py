"""Ray-shift tables: the bundled file, generation, files, sampling, NumPy vs Dr.Jit."""
from __future__ import annotations

import json
import math
import os
import pathlib

import numpy as np
import pytest
from scipy import stats

from airr.optics import RayShiftTable, default_table_path, simulate_ray_shift
from airr.optics import ray_shift_table as rst
from airr.optics import tables

BUNDLED = pathlib.Path(__file__).resolve().parents[2] / "data" / "ray_shift_tables.npz"


@pytest.fixture(scope="module")
def bundled() -> RayShiftTable:
    return RayShiftTable.load()


@pytest.fixture(scope="module")
def small() -> RayShiftTable:
    """A small fresh table: 5 x 3 cells, 40k rays each (0.3 s)."""
    return RayShiftTable.generate(40_000, seed=0, theta_deg=[0, 10, 20, 30, 40], phi_deg=[0, 20, 40])


def _write_npz(path: pathlib.Path, table: RayShiftTable, **override) -> None:
    arrays = dict(theta_deg=table.theta_deg, phi_deg=table.phi_deg, quantiles=table.quantiles,
                  mean_shift=table.mean_shift, efficiency=table.efficiency,
                  n_retroreflected=table.n_retroreflected, format_version=np.array(rst.FORMAT_VERSION))
    arrays.update(override)
    np.savez(path, **{k: v for k, v in arrays.items() if v is not None})


# ---- the bundled table --------------------------------------------------------------------
def test_bundled_table_is_found_and_laid_out_as_documented(bundled):
    assert default_table_path().resolve() == BUNDLED.resolve()
    assert bundled.path == default_table_path()
    np.testing.assert_array_equal(bundled.theta_deg, np.arange(0, 51, 2.0))
    np.testing.assert_array_equal(bundled.phi_deg, np.arange(0, 56, 5.0))
    assert bundled.quantiles.shape == (26, 12, 129)
    assert bundled.mean_shift.shape == bundled.efficiency.shape == (26, 12)
    assert np.all(np.diff(bundled.quantiles, axis=2) >= 0)
    assert BUNDLED.stat().st_size < 1_000_000
    meta = json.loads(BUNDLED.with_suffix(".json").read_text())
    for key in ("command", "seed", "n_rays_per_cell", "date", "numpy_version", "format_version", "arrays"):
        assert key in meta, key
    assert meta["arrays"]["quantiles"] == [26, 12, 129]
    assert meta["command"].startswith("python -m airr.optics.tables")


def test_bundled_table_has_the_sheet_symmetry(bundled):
    # C6v of the sheet: phi -> -phi (phi_j -> phi_{-j}); the 60-degree period is built into
    # the grid, its physics is tested in test_corner_cube.py. Tolerance: 5 binomial sigmas.
    n = bundled.n_rays_per_cell
    mirror = (-np.arange(12)) % 12
    eff = bundled.efficiency
    sigma = np.sqrt(np.maximum(eff * (1 - eff), 1e-12) * 2 / n)
    assert np.all(np.abs(eff - eff[:, mirror]) <= 5 * sigma + 1e-12)
    # and the efficiency falls with theta at every phi (or stays at 0 past the cut-off)
    assert np.all((np.diff(eff, axis=0) < 0) | ((eff[1:] == 0) & (eff[:-1] == 0)))


def test_bundled_table_is_what_its_command_makes(bundled):
    # Each cell has its own random stream (seed, i_theta, i_phi): re-running two cells with
    # the recorded seed and ray count must give the committed numbers bit for bit.
    n, seed = bundled.n_rays_per_cell, bundled.metadata["seed"]
    levels = bundled.levels
    for i, j in [(0, 0), (17, 7)]:
        s = rst._cell_samples(float(bundled.theta_deg[i]), float(bundled.phi_deg[j]), n, seed, i, j)
        assert s.size == bundled.n_retroreflected[i, j]
        np.testing.assert_array_equal(np.quantile(s, levels), bundled.quantiles[i, j])
        assert s.mean() == bundled.mean_shift[i, j]


def test_bundled_table_agrees_with_a_fresh_regeneration(capsys):
    assert tables.main(["--check"]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "FAIL" not in out


def test_check_detects_a_table_that_is_off(small, tmp_path):
    good = tables.check_table(small, n_rays_per_cell=40_000, theta_deg=[0, 20], phi_deg=[0, 20])
    assert good.ok
    # 3 % more shift everywhere: the KS distance sees it
    wider = RayShiftTable(small.theta_deg, small.phi_deg, small.quantiles * 1.03, small.mean_shift,
                          small.efficiency, small.n_retroreflected, small.metadata)
    assert not tables.check_table(wider, 40_000, theta_deg=[0, 20], phi_deg=[0, 20]).ok
    # 2 % less efficiency: the binomial z sees it
    dimmer = RayShiftTable(small.theta_deg, small.phi_deg, small.quantiles, small.mean_shift,
                           small.efficiency * 0.98, small.n_retroreflected, small.metadata)
    assert not tables.check_table(dimmer, 40_000, theta_deg=[0, 20], phi_deg=[0, 20]).ok


def test_cli_check_exit_codes_for_unreadable_tables(tmp_path, capsys):
    assert tables.main(["--check", "--out", str(tmp_path / "none.npz")]) == 2
    assert "no ray-shift table at" in capsys.readouterr().err
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip file")
    assert tables.main(["--check", "--out", str(bad)]) == 2
    assert "is not a readable .npz table" in capsys.readouterr().err


def test_cli_regenerates_a_table(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(tables, "DEFAULT_THETA_DEG", np.array([0.0, 25.0]))
    monkeypatch.setattr(tables, "DEFAULT_PHI_DEG", np.array([0.0, 30.0]))
    out = tmp_path / "t.npz"
    assert tables.main(["--n-rays-per-cell", "2000", "--seed", "3", "--out", str(out), "--jobs", "1"]) == 0
    table = RayShiftTable.load(out)
    assert table.metadata["seed"] == 3 and table.metadata["n_rays_per_cell"] == 2000
    assert table.metadata["command"] == f"python -m airr.optics.tables --n-rays-per-cell 2000 --seed 3 --out {out}"
    assert "wrote" in capsys.readouterr().out


# ---- generation ----------------------------------------------------------------------------
def test_generate_matches_direct_simulation(small):
    assert small.quantiles.shape == (5, 3, 129)
    # cell (20 deg, 20 deg): efficiency within 4.5 binomial sigmas of a fresh simulation
    fresh = simulate_ray_shift(20.0, 20.0, 400_000, seed=99, orientation="both")
    sigma = math.sqrt(fresh.efficiency * (1 - fresh.efficiency) * (1 / 40_000 + 1 / 400_000))
    assert abs(small.efficiency[2, 1] - fresh.efficiency) < 4.5 * sigma
    assert small.quantiles[0, 0, -1] <= 2 * math.sqrt(2) / 3 + 1e-12
    assert small.n_retroreflected[0, 0] == round(small.efficiency[0, 0] * 40_000)


@pytest.mark.slow
def test_generate_does_not_depend_on_the_number_of_jobs():
    kw = dict(theta_deg=[10, 30], phi_deg=[0, 30], n_quantiles=17)
    a = RayShiftTable.generate(5000, seed=4, jobs=1, **kw)
    b = RayShiftTable.generate(5000, seed=4, jobs=2, **kw)
    np.testing.assert_array_equal(a.quantiles, b.quantiles)
    np.testing.assert_array_equal(a.efficiency, b.efficiency)


def test_cells_past_the_cut_off_copy_the_last_cell_with_rays():
    # at phi = 30 nothing retroreflects beyond theta = 39.2 deg
    t = RayShiftTable.generate(20_000, seed=1, theta_deg=[36, 40, 44], phi_deg=[0, 30], n_quantiles=9)
    assert t.efficiency[1, 1] == t.efficiency[2, 1] == 0.0 and t.n_retroreflected[1, 1] == 0
    np.testing.assert_array_equal(t.quantiles[1, 1], t.quantiles[0, 1])
    np.testing.assert_array_equal(t.quantiles[2, 1], t.quantiles[0, 1])
    assert t.efficiency[2, 0] > 0


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(n_rays_per_cell=0), r"^RayShiftTable\.generate\(\): n_rays_per_cell=0 must be an integer >= 1$"),
        (dict(n_rays_per_cell=10, seed=-1), r"seed=-1 must be an integer >= 0$"),
        (dict(n_rays_per_cell=10, n_quantiles=1), r"n_quantiles=1 must be an integer >= 2$"),
        (dict(n_rays_per_cell=10, theta_deg=[0, 1, 3]), r"generate\(\): theta_deg must be uniformly spaced"),
        (dict(n_rays_per_cell=10, theta_deg=[0, 90]), r"theta_deg must be finite and in \[0, 90\)"),
        (dict(n_rays_per_cell=10, phi_deg=[0, 10]), r"phi_deg must cover one 60-degree period uniformly"),
    ],
)
def test_generate_refuses_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RayShiftTable.generate(**kwargs)


# ---- files -------------------------------------------------------------------------------
def test_save_and_load_round_trip(small, tmp_path):
    path = small.save(tmp_path / "t.npz")
    back = RayShiftTable.load(path)
    for name in ("theta_deg", "phi_deg", "quantiles", "mean_shift", "efficiency", "n_retroreflected"):
        np.testing.assert_array_equal(getattr(back, name), getattr(small, name))
    assert back.metadata["seed"] == 0 and back.n_rays_per_cell == 40_000
    assert sorted(os.listdir(tmp_path)) == ["t.json", "t.npz"]  # no temporary files left


def test_failed_save_writes_nothing(small, tmp_path, monkeypatch):
    with pytest.raises(ValueError, match=r"RayShiftTable.save\(\): path must end in '.npz', got"):
        small.save(tmp_path / "t.dat")
    with pytest.raises(FileNotFoundError):
        small.save(tmp_path / "missing" / "t.npz")

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez_compressed", broken)
    with pytest.raises(OSError, match="disk full"):
        small.save(tmp_path / "t.npz")
    assert os.listdir(tmp_path) == []


def test_failed_save_keeps_the_previous_file(small, tmp_path, monkeypatch):
    path = small.save(tmp_path / "t.npz")
    before = path.read_bytes()
    monkeypatch.setattr(rst, "_json_text", lambda *a, **k: (_ for _ in ()).throw(TypeError("not serialisable")))
    with pytest.raises(TypeError):
        small.save(path)
    assert path.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["t.json", "t.npz"]


def test_load_missing_file_names_the_path(tmp_path, monkeypatch):
    missing = tmp_path / "nope.npz"
    with pytest.raises(FileNotFoundError, match=r"RayShiftTable.load\(\): no ray-shift table at '.*nope.npz'"):
        RayShiftTable.load(missing)
    monkeypatch.setenv("AIRR_RAY_SHIFT_TABLE", str(missing))
    assert default_table_path() == missing
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        RayShiftTable.load()


def test_load_refuses_corrupt_or_mismatched_files(small, tmp_path):
    p = tmp_path / "t.npz"
    p.write_bytes(b"\x00" * 100)
    with pytest.raises(ValueError, match=r"RayShiftTable.load\(\): '.*t.npz' is not a readable .npz table"):
        RayShiftTable.load(p)

    _write_npz(p, small, efficiency=None)
    with pytest.raises(ValueError, match=r"'.*t.npz' lacks the array\(s\) efficiency"):
        RayShiftTable.load(p)

    _write_npz(p, small, quantiles=small.quantiles[:, :2])
    with pytest.raises(ValueError, match=r"'.*t.npz': quantiles must have shape \(n_t, n_p, n_q\) = \(5, 3, >=2\)"):
        RayShiftTable.load(p)

    _write_npz(p, small, quantiles=small.quantiles[..., ::-1])
    with pytest.raises(ValueError, match=r"'.*t.npz': quantiles must be finite, >= 0 and non-decreasing"):
        RayShiftTable.load(p)

    _write_npz(p, small, efficiency=small.efficiency * np.nan)
    with pytest.raises(ValueError, match=r"efficiency must be finite"):
        RayShiftTable.load(p)

    _write_npz(p, small, format_version=np.array(99))
    with pytest.raises(ValueError, match=r"has format_version 99; this airr reads 1"):
        RayShiftTable.load(p)

    small.save(p)
    side = p.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta["arrays"]["quantiles"] = [5, 3, 65]
    side.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"sidecar '.*t.json' says quantiles has shape \(5, 3, 65\), but"):
        RayShiftTable.load(p)
    meta["arrays"]["quantiles"] = [5, 3, 129]
    meta["n_rays_per_cell"] = 123
    side.write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=r"sidecar '.*t.json' says n_rays_per_cell is 123, but '.*t.npz' holds 40000"):
        RayShiftTable.load(p)
    side.unlink()
    _write_npz(p, small, efficiency=small.efficiency * 0.99, n_rays_per_cell=np.array(40_000))
    with pytest.raises(ValueError, match=r"'.*t.npz': efficiency disagrees with n_retroreflected / n_rays_per_cell"):
        RayShiftTable.load(p)
    side.write_text("{ not json")
    with pytest.raises(ValueError, match=r"sidecar '.*t.json' is not valid JSON metadata"):
        RayShiftTable.load(p)


# ---- NumPy sampling and interpolation ------------------------------------------------------
def test_samples_reproduce_the_simulated_distribution(bundled):
    rng = np.random.default_rng(10)
    for theta, phi in [(0.0, 0.0), (20.0, 15.0), (34.0, 50.0), (31.0, 12.5)]:  # the last is off-grid
        fresh = simulate_ray_shift(theta, phi, 100_000, seed=11, orientation="both").shift_magnitudes
        drawn = bundled.sample(theta, phi, rng.random(fresh.size))
        # two-sample KS; off the grid the interpolation adds a bias of ~0.003 in D, far below
        # the 1e-3 critical value (0.009 for these sizes)
        assert stats.ks_2samp(fresh, drawn).pvalue > 1e-3, (theta, phi)
        # the mean of the drawn values is the table's mean, to 5 standard errors
        assert abs(drawn.mean() - bundled.mean_shift_at(theta, phi)) < 5 * drawn.std() / math.sqrt(drawn.size) + 1e-3


def test_sample_interpolates_as_documented(bundled):
    q = bundled.quantiles
    # u = 0 / 1 give the cell's minimum / maximum, u between two levels is linear
    assert bundled.sample(20.0, 15.0, 0.0) == q[10, 3, 0]
    assert bundled.sample(20.0, 15.0, 1.0) == q[10, 3, -1]
    u = (5 + 0.25) / 128
    assert bundled.sample(20.0, 15.0, u) == pytest.approx(0.75 * q[10, 3, 5] + 0.25 * q[10, 3, 6], abs=1e-14)
    # linear in theta between nodes, periodic in phi
    s = bundled.sample
    assert s(21.0, 15.0, u) == pytest.approx(0.5 * (s(20.0, 15.0, u) + s(22.0, 15.0, u)))
    np.testing.assert_allclose(bundled.sample(21.0, [15.0 - 120, 75.0, 15.0 + 360], u), bundled.sample(21.0, 15.0, u))
    assert s(21.0, 57.5, u) == pytest.approx(0.5 * (s(21.0, 55.0, u) + s(21.0, 0.0, u)))
    # broadcasting and monotonicity in u
    out = bundled.sample(np.array([[10.0], [30.0]]), 7.0, np.linspace(0, 1, 50))
    assert out.shape == (2, 50) and np.all(np.diff(out, axis=1) >= 0)
    # efficiency and mean at nodes are the stored values
    assert bundled.efficiency_at(20.0, 15.0) == bundled.efficiency[10, 3]
    assert bundled.mean_shift_at(50.0, 55.0) == bundled.mean_shift[25, 11]
    np.testing.assert_allclose(bundled.efficiency_at(21.0, 17.5),
                               bundled.efficiency[10:12, 3:5].mean(), rtol=1e-12)


def test_efficiency_off_the_grid_matches_simulation(bundled):
    # bilinear interpolation error of a smooth curve over 2 deg steps: < 0.003 here
    for theta, phi in [(13.0, 2.5), (31.0, 12.5), (45.0, 42.5)]:
        fresh = simulate_ray_shift(theta, phi, 200_000, seed=12, orientation="both")
        assert abs(bundled.efficiency_at(theta, phi) - fresh.efficiency) < 0.003 + 4.5 * fresh.efficiency_std_error


@pytest.mark.parametrize("method", ["sample", "efficiency_at", "mean_shift_at"])
@pytest.mark.parametrize("theta", [51.0, -1.0, float("nan")])
def test_numpy_lookups_refuse_theta_outside_the_table(bundled, method, theta):
    args = (theta, 0.0, 0.5) if method == "sample" else (theta, 0.0)
    match = rf"RayShiftTable.{method}\(\): theta_deg must be within the table's range \[0, 50\] degrees, got"
    with pytest.raises(ValueError, match=match):
        getattr(bundled, method)(*args)


def test_numpy_sample_refuses_bad_u_and_phi(bundled):
    with pytest.raises(ValueError, match=r"sample\(\): u must be in \[0, 1\], got 1.5"):
        bundled.sample(10.0, 0.0, [0.2, 1.5])
    with pytest.raises(ValueError, match=r"sample\(\): phi_deg must be finite, got nan"):
        bundled.sample(10.0, float("nan"), 0.5)


# ---- Dr.Jit versions ---------------------------------------------------------------------
def test_drjit_lookups_agree_with_numpy(bundled, mi_variant):
    import mitsuba as mi

    rng = np.random.default_rng(13)
    n = 20_000
    theta = rng.uniform(0, 50, n)
    phi = rng.uniform(-200, 400, n)
    u = rng.random(n)
    u[:5] = [0.0, 1.0, 0.5, 1.0 / 128, 127.0 / 128]
    theta[:3] = [0.0, 50.0, 24.0]
    phi[:3] = [0.0, 55.0, 60.0]
    f = lambda a: mi.Float(a.astype(np.float32))  # noqa: E731
    # the tables are float32 on the Dr.Jit side: agreement to a few float32 ulps of ~1
    th32, ph32, u32 = (a.astype(np.float32).astype(np.float64) for a in (theta, phi, u))
    np.testing.assert_allclose(bundled.sample_drjit(f(theta), f(phi), f(u)).numpy(),
                               bundled.sample(th32, ph32, u32), rtol=0, atol=2e-5)
    np.testing.assert_allclose(bundled.efficiency_drjit(f(theta), f(phi)).numpy(),
                               bundled.efficiency_at(th32, ph32), rtol=0, atol=2e-5)
    np.testing.assert_allclose(bundled.mean_shift_drjit(f(theta), f(phi)).numpy(),
                               bundled.mean_shift_at(th32, ph32), rtol=0, atol=2e-5)


def test_drjit_lookups_clamp_theta(bundled, mi_variant):
    import mitsuba as mi

    out = bundled.sample_drjit(mi.Float([60.0, -5.0, 89.0]), mi.Float([10.0] * 3), mi.Float([0.5, 0.5, 2.0]))
    np.testing.assert_allclose(out.numpy(), [bundled.sample(50.0, 10.0, 0.5), bundled.sample(0.0, 10.0, 0.5),
                                             bundled.sample(50.0, 10.0, 1.0)], atol=2e-5)
    eff = bundled.efficiency_drjit(mi.Float([70.0]), mi.Float([10.0])).numpy()
    np.testing.assert_allclose(eff, [bundled.efficiency_at(50.0, 10.0)], atol=2e-6)


def test_drjit_lookups_reuse_their_kernel_for_new_values(bundled, mi_variant):
    import drjit as dr
    import mitsuba as mi

    rng = np.random.default_rng(14)

    def inputs():
        # New values in buffers that Dr.Jit allocated itself, as the renderer's are (Dr.Jit
        # specialises a kernel on the alignment of a buffer wrapped from NumPy).
        args = [mi.Float(rng.uniform(lo, hi, 1000).astype(np.float32)) + dr.opaque(mi.Float, 0.0)
                for lo, hi in ((0, 50), (0, 360), (0, 1))]
        dr.eval(*args)
        return args

    def call(args):
        out = bundled.sample_drjit(*args), bundled.efficiency_drjit(*args[:2])
        dr.eval(*out)
        return out

    call(inputs())  # compiles (or finds) the kernel and uploads the tables
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        hits = []
        for _ in range(3):
            args = inputs()
            dr.kernel_history_clear()
            call(args)
            hits += [k["cache_hit"] for k in dr.kernel_history() if k.get("type") == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert len(hits) == 3 and all(hits), hits

    # Python numbers are made opaque: a new scalar value reuses the kernel too
    u = inputs()[2]
    dr.eval(bundled.sample_drjit(12.0, 7.0, u))
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history_clear()
        dr.eval(bundled.sample_drjit(31.5, 44.0, u))
        hits = [k["cache_hit"] for k in dr.kernel_history() if k.get("type") == dr.KernelType.JIT]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert hits and all(hits), hits


def test_drjit_lookups_accept_ad_inputs(bundled, mi_variant):
    import drjit as dr
    import mitsuba as mi

    theta, phi, u = mi.Float([10.0, 30.0]), mi.Float([5.0, 40.0]), mi.Float([0.3, 0.9])
    for x in (theta, phi, u):
        dr.enable_grad(x)
    s = bundled.sample_drjit(theta * 1.0, phi + 0.0, u * 1.0)
    assert not dr.grad_enabled(s)
    # the renderer differentiates through the scale c that multiplies the shift
    c = mi.Float(0.5)
    dr.enable_grad(c)
    shift = c * s * bundled.efficiency_drjit(theta, phi)
    dr.backward(dr.sum(shift))
    th, ph = [10.0, 30.0], [5.0, 40.0]
    expected = np.sum(bundled.sample(th, ph, [0.3, 0.9]) * bundled.efficiency_at(th, ph))
    assert dr.grad(c)[0] == pytest.approx(expected, rel=1e-5)


def test_drjit_lookups_work_inside_a_symbolic_loop(bundled, mi_variant):
    import drjit as dr
    import mitsuba as mi

    theta = mi.Float([5.0, 25.0, 45.0])
    acc, i = mi.Float(0.0, 0.0, 0.0), mi.UInt32(0)

    def body(acc, i):
        u = mi.Float(i) * 0.25
        return acc + bundled.sample_drjit(theta, mi.Float(10.0), u), i + 1

    acc, i = dr.while_loop((acc, i), lambda acc, i: i < 5, body, mode="symbolic")
    expected = sum(bundled.sample([5.0, 25.0, 45.0], 10.0, k * 0.25) for k in range(5))
    np.testing.assert_allclose(acc.numpy(), expected, atol=1e-4)


# ---- the constructor -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "change,match",
    [
        (dict(theta_deg=[0, 10, 30, 40, 50]), r"RayShiftTable\(\): theta_deg must be uniformly spaced"),
        (dict(theta_deg=[0]), r"theta_deg must be 1-D with at least 2 angles"),
        (dict(phi_deg=[0, 10, 20]), r"phi_deg must cover one 60-degree period uniformly \(step 60/n_p = 20\)"),
        (dict(efficiency=np.full((5, 3), 1.5)), r"efficiency must be in \[0, 1\]"),
        (dict(mean_shift=np.zeros((3, 5))), r"mean_shift must have shape \(n_t, n_p\) = \(5, 3\), got \(3, 5\)"),
    ],
)
def test_constructor_refuses_bad_arrays(small, change, match):
    args = dict(theta_deg=small.theta_deg, phi_deg=small.phi_deg, quantiles=small.quantiles,
                mean_shift=small.mean_shift, efficiency=small.efficiency)
    args.update(change)
    with pytest.raises(ValueError, match=match):
        RayShiftTable(**args)


def test_arrays_are_read_only(small):
    with pytest.raises(ValueError):
        small.quantiles[0, 0, 0] = 1.0
