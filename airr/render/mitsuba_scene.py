"""A pure function from a :class:`~airr.scene.SceneConfig` to a Mitsuba scene dict.

Geometry and image conventions: :mod:`airr.scene`. The dict is plain data (easy to
test and diff); :func:`scene_dict` imports the plugins so that ``mi.load_dict`` finds them.
"""
from __future__ import annotations

import math
import pathlib
from typing import Any

import mitsuba as mi
import numpy as np

from airr._cache import LRUCache
from airr.scene import SceneConfig, camera_fov_deg, camera_frame, edge_source_image
from airr.render.variant import ensure_variant

ensure_variant()

from airr.render import bsdf as _bsdf  # noqa: E402,F401  (registers airr_retroreflector)
from airr.render import bsdf_mmap as _bsdf_mmap  # noqa: E402,F401  (registers airr_mmap)
from airr.render import integrator as _integrator  # noqa: E402,F401  (registers airr)

#: Side (mm) of the beam splitter and the sheet: large enough that no traced ray misses them.
_PLANE_SIZE_MM = 4000.0


def load_source_image(path: str | pathlib.Path) -> np.ndarray:
    """Reads a source image file as a float32 (H, W) luminance array (linear, as stored)."""
    from airr.mtf.io import read_image

    p = pathlib.Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"SceneConfig: source_image file {str(p)!r} does not exist.")
    try:
        return read_image(p).astype(np.float32)
    except ValueError as exc:
        raise ValueError(f"SceneConfig: source_image: {exc}") from None


def source_array(cfg: SceneConfig) -> np.ndarray:
    """The source pattern the scene shows: the configured image file, else the slanted edge.

    The slanted edge is cached (read-only) by the fields it depends on: a fit's scenes
    (every distance and angle, mid-air and direct views) share one display, whose enlarged
    texture (4096^2 texels for the bundled fit) was most of a scene's load when built per
    scene (docs/benchmarks.md, "The default fit's time").
    """
    if cfg.source_image:
        return load_source_image(cfg.source_image)

    def build() -> np.ndarray:
        img = edge_source_image(cfg)
        img.setflags(write=False)
        return img

    return _EDGE_SOURCES.get_or_build(_edge_source_key(cfg), build)


#: Displays the cache below holds (the least recently used goes first), and airr.render.interop's textures.
_EDGE_CACHE_SIZE = 4
#: Slanted-edge textures by :func:`_edge_source_key` (a few at most: 64 MB each at 4096^2).
_EDGE_SOURCES: LRUCache[np.ndarray] = LRUCache(_EDGE_CACHE_SIZE)


def _edge_source_key(cfg: SceneConfig) -> tuple:
    """The fields :func:`airr.scene.edge_source_image` reads (texel grid, edge, levels)."""
    return (
        float(cfg.display_size_mm), int(cfg.source_texture_resolution), float(cfg.edge_angle_deg),
        float(cfg.edge_blur_mm), float(cfg.dark_level), float(cfg.bright_level),
    )


def bitmap_from_source(source: np.ndarray) -> mi.Bitmap:
    """The emitter bitmap for a source in mid-air-image layout (row 0 at +y).

    Mitsuba's texture v axis runs along the rectangle's local +y, i.e. world +y on the
    source, and v = 0 is the bitmap's first row, so the rows are flipped here.
    """
    return mi.Bitmap(np.ascontiguousarray(source[::-1, :, None], dtype=np.float32))


def _plate_bsdf(cfg: SceneConfig, a: float, c_mm: float, mu: float) -> dict:
    """The ``airr_mmap`` BSDF of a scene's plate (initial a, slit spacing c_mm, mu)."""
    return {
        "type": "airr_mmap",
        "a": float(a),
        "mu": float(mu),
        "c_mm": float(c_mm),
        "height_ratio": float(cfg.mmap_height_ratio),
        "lattice_azimuth_deg": float(cfg.lattice_azimuth_deg),
        "k_lobes": float(cfg.k_lobes),
        "diffraction": bool(cfg.diffraction),
        "effective_area": bool(cfg.effective_area),
        "stray_paths": bool(cfg.stray_paths),
    }


def scene_dict(
    cfg: SceneConfig,
    a: float = 600.0,
    c_mm: float = 0.2,
    mu: float = 0.8,
    *,
    source: np.ndarray | None = None,
    direct_view: bool = False,
) -> dict:
    """The Mitsuba scene dict of an AIRR or MMAP setup (``cfg.device``).

    Shape ids: ``beam_splitter``, ``sheet``, ``source`` for AIRR; ``plate`` (BSDF
    ``airr_mmap``) and ``source`` for the MMAP.

    Args:
        cfg: the scene (validated here).
        a, c_mm, mu: initial values of the device's parameters (they are updated in place
            between renders; see :mod:`airr.render.api`); for the MMAP c_mm is the slit spacing.
        source: optional float32 (H, W) source pattern in mid-air-image layout covering the
            display; default :func:`source_array`.
        direct_view: build the integrator that sees the source directly (Eq. 8).
    """
    cfg.validate()
    T = mi.ScalarTransform4f
    L = cfg.floating_distance_mm
    origin, target, up = camera_frame(cfg)
    # (the bitmap is not kept: a loaded scene copies it into its texture, and the scenes of one
    # display share that texture, airr.render.interop)
    src = source_array(cfg) if source is None else np.asarray(source, dtype=np.float32)
    bitmap = bitmap_from_source(src)
    # source: plane x = L facing -x; local x -> world +z, local y -> world +y, normal -> -x
    to_source = T([[0, 0, -1, L], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]]) @ T().scale(
        0.5 * cfg.display_size_mm
    )
    # beam splitter: plane z = x; local x -> (1, 0, 1)/sqrt2, local y -> +y, normal (-1,0,1)/sqrt2
    s = 1.0 / math.sqrt(2.0)
    to_bs = T([[s, 0, -s, 0], [0, 1, 0, 0], [s, 0, s, 0], [0, 0, 0, 1]]) @ T().scale(0.5 * _PLANE_SIZE_MM)
    to_sheet = T().translate([0.0, 0.0, -cfg.retroreflector_distance_mm]) @ T().scale(0.5 * _PLANE_SIZE_MM)
    sheet_bsdf = {
        "type": "airr_retroreflector",
        "a": float(a),
        "mu": float(mu),
        "c_mm": float(c_mm),
        "alpha": float(cfg.alpha),
        "eta": float(cfg.eta),
        "lattice_azimuth_deg": float(cfg.lattice_azimuth_deg),
        "k_lobes": float(cfg.k_lobes),
        "diffraction": bool(cfg.diffraction),
        "effective_area": bool(cfg.effective_area),
        "angle_dependent_shift": bool(cfg.angle_dependent_shift),
    }
    if cfg.shift_table:
        sheet_bsdf["shift_table"] = str(cfg.shift_table)
    integrator = {
        "type": "airr",
        "bs_reflectance": float(cfg.bs_reflectance),
        "bs_transmittance": float(cfg.bs_transmittance),
        "stray_paths": bool(cfg.stray_paths),
        "ray_shift": bool(cfg.ray_shift),
        "direct_view": bool(direct_view),
        "floating_distance_mm": float(L),
    }
    if cfg.device == "mmap":
        # the plate where the beam splitter stands (its mid-plane z = x, facing the camera)
        integrator["device"] = "mmap"
        devices = {"plate": {"type": "rectangle", "to_world": to_bs, "bsdf": _plate_bsdf(cfg, a, c_mm, mu)}}
    else:
        devices = {
            "beam_splitter": {"type": "rectangle", "to_world": to_bs, "bsdf": {"type": "diffuse"}},
            "sheet": {"type": "rectangle", "to_world": to_sheet, "bsdf": sheet_bsdf},
        }
    return {
        "type": "scene",
        "integrator": integrator,
        "sensor": {
            "type": "perspective",
            "fov": camera_fov_deg(cfg),
            "fov_axis": "x",
            "to_world": T().look_at(origin=origin.tolist(), target=target.tolist(), up=up.tolist()),
            "sampler": {"type": "independent", "sample_count": int(cfg.spp)},
            "film": {
                "type": "hdrfilm",
                "width": int(cfg.resolution),
                "height": int(cfg.resolution),
                "pixel_format": "luminance",
                "rfilter": {"type": "box"},
                "sample_border": False,
            },
        },
        **devices,
        "source": {
            "type": "rectangle",
            "to_world": to_source,
            "emitter": {
                "type": "area",
                "radiance": {
                    "type": "bitmap",
                    "bitmap": bitmap,
                    "raw": True,
                    "filter_type": "bilinear",
                    "wrap_mode": "clamp",
                },
            },
        },
    }
