"""The reduced (analytic) mid-air image at observation angle 0 (docs/design-notes.md, section 4).

At 0 degrees the mid-air image is the source pattern S (image-plane coordinates, see
:mod:`airr.scene`) convolved with one PSF (diffraction x ray shift, conventions in
:mod:`airr.reduced.otf`), averaged over square pixels of pitch p = image_size_mm / resolution
and scaled pixel by pixel by the renderer's retro weight R_bs T_bs mu A (1 - F)² along that
pixel's camera rays (:func:`airr.reduced.gain.retro_gain_map`; within 0.2 % of the
normal-incidence factor :func:`airr.reduced.otf.luminance_factor`, and the difference
between the two was the largest systematic one between renderer and reduced model). The
result covers the render's ROI: a square of ``image_size_mm`` centred on the image-plane
origin, ``resolution``² pixels, row 0 at the top (+y), column 0 at the left (-x): the same
layout as ``airr.render_midair``.

How it is computed (all of it a torch expression, so differentiable in a, c_mm, mu and the
source texels):

1. A square grid of cells of side q = p / oversample tiles the ROI exactly and extends
   it by n_pad cells on every side, n_pad = ceil(reach / q) + 1, with
   reach = R tan(K pi / a) max_k(|cos beta_k| + |sin beta_k|) + c * 2 sqrt(2) / 3 the PSF's
   largest extent along x or y (only the terms that are switched on). The grid size is
   rounded up to a fast FFT length; the extra cells go to the bottom and right.
2. The source's exact average over every cell (:mod:`airr.reduced.source`: the bilinear,
   border-clamped texture, zero outside the display) gives g. No sampling error here.
3. g is convolved with the PSF by one real FFT: G(f) T_psf(f) with the analytic transfer
   T_psf = T_diff T_shift at the grid's frequencies (row frequency f_v = -f_y, since rows run
   along -y). Since the PSF's support is within the padding, the circular convolution does
   not wrap into the ROI. This step is exact for a band-limited g; its error is the alias of
   g's content above the cell Nyquist 1 / (2q) (the sharp edge), which the cell average
   suppresses near the aliasing frequencies k / q (sinc(f q) zeros) and which T_psf damps:
   it is largest when the PSF is sharp (diffraction off, small c).
4. The ROI's cells are averaged ``oversample`` x ``oversample`` into pixels. A pixel is
   exactly tiled by its cells, so this is the exact box filter of the blurred image.

The default ``oversample=None`` picks the largest oversampling in [2, 8] whose grid stays
within :data:`AUTO_GRID_CELLS` cells per side: a wide (diffraction) PSF needs a wide
padding but little oversampling, a sharp one the reverse, at about the same cost, and the
automatic choice keeps the sampling error against a much finer grid small for sharp and
wide PSFs alike, where a fixed oversample of 1 or 2 does not (the error per case:
``python -m airr.bench.reduced_model accuracy=true``, recorded in docs/benchmarks.md, "Figures
behind the other modules' docstrings").

An independent Monte Carlo of the same physics agrees within its noise (tests/reduced).

For ``device="mmap"`` the PSF and the gain are the plate's (:mod:`airr.reduced.mmap`: the
slit lobe along its two axes, the image class's shift with its mean, the cell's fraction
times mu per reflection along each pixel's rays); the grid and the box filter are the same.

"""
from __future__ import annotations

import math

import torch
import torch.autograd.forward_ad as fwAD

from airr._cache import LRUCache
from airr._validate import number
from airr.reduced._common import (
    as_tensor,
    check_diffraction_a,
    check_positive,
    check_scene,
    check_unit_interval,
    fast_fft_length,
    pick_dtype_device,
)
from airr.reduced.gain import retro_gain_map
from airr.reduced.mmap import mmap_gain_map, mmap_psf_reach_mm, mmap_transfer
from airr.reduced.otf import MAX_SHIFT, _lattice_betas, _psf_transfer
from airr.reduced.source import box_average_bilinear, shared_default_source
from airr.optics.parameters import RetroreflectorParameters
from airr.scene import SceneConfig

#: Grid side (cells) the automatic oversampling aims to stay within.
AUTO_GRID_CELLS = 1024
#: Range of the automatic oversampling (cells per pixel side).
AUTO_OVERSAMPLE_RANGE = (2, 8)
#: Largest FFT grid side accepted (cells); beyond it the PSF reach is unreasonable.
MAX_GRID_CELLS = 4096


def psf_reach_mm(scene: SceneConfig, a: float, c_mm: float, k_lobes: float | None = None) -> float:
    """Largest |x| or |y| extent of the PSF (mm): diffraction box plus the longest shift."""
    k = scene.k_lobes if k_lobes is None else k_lobes
    if scene.device == "mmap":
        return mmap_psf_reach_mm(scene.replace(k_lobes=k), a, c_mm)
    reach = 0.0
    if scene.diffraction:
        h = scene.path_length_mm * math.tan(k * math.pi / a)
        betas = _lattice_betas(scene.lattice_azimuth_deg)
        spread = max(abs(math.cos(b)) + abs(math.sin(b)) for b in betas)
        reach += h * spread
    if scene.ray_shift:
        reach += c_mm * MAX_SHIFT
    return reach


def auto_oversample(scene: SceneConfig, reach_mm: float) -> int:
    """Cells per pixel side for a PSF of the given reach (module docstring, "default")."""
    lo, hi = AUTO_OVERSAMPLE_RANGE
    pad_pixels = 2 * math.ceil(reach_mm / scene.pixel_pitch_mm) + 2
    return max(lo, min(hi, AUTO_GRID_CELLS // (scene.resolution + pad_pixels)))


def render_midair_analytic(
    scene: SceneConfig,
    a: float | torch.Tensor,
    c_mm: float | torch.Tensor,
    mu: float | torch.Tensor,
    *,
    source: torch.Tensor | None = None,
    oversample: int | None = None,
) -> torch.Tensor:
    """The mid-air image at observation angle 0 by the reduced (analytic) model.

    Call with gradients enabled on the tensors you need derivatives for; nothing is detached
    except the sampling geometry (grid size, padding, oversampling), which is chosen from the
    values. It changes in steps as a or c_mm move, and the image with it by up to the
    sampling error (module docstring); pass a fixed ``oversample`` in a fit to keep only the
    padding steps, which are far smaller (docs/benchmarks.md).

    Args:
        scene: a :class:`~airr.scene.SceneConfig` with ``observation_angle_deg == 0``;
            its switches ``diffraction``, ``ray_shift`` and ``effective_area`` are honoured.
        a: diffraction parameter (1/rad), > 0 (and > 2 * k_lobes with diffraction on);
            a float or a one-element tensor.
        c_mm: corner size c (mm), > 0; float or one-element tensor.
        mu: retroreflectance in [0, 1]; float or one-element tensor.
        source: optional (H, W) source texels (luminance, linear) over the whole display
            square, row 0 at +y, column 0 at -x (the layout of
            :func:`airr.scene.edge_source_image`), read as a bilinear, border-clamped
            texture. Default: ``edge_source_image(scene)``.
        oversample: cells per pixel side of the convolution grid (>= 1); ``None`` picks it
            from the PSF's reach (:func:`auto_oversample`).

    Returns:
        (resolution, resolution) tensor, luminance relative to the source's units; dtype and
        device of the first floating tensor among a, c_mm, mu, source (float32 on the CPU
        if none is a tensor).

    Raises:
        ValueError: for NaN or non-positive a or c_mm, mu outside [0, 1], a source that is
            not 2-D, an oblique scene (use the renderer, ``airr.render_midair``), a scene
            with ``source_image`` set and no ``source`` given, or a PSF too wide to grid.
    """
    api = "airr.reduced.render_midair_analytic()"
    check_scene(api, scene)
    if scene.device == "mmap" and scene.stray_paths:
        raise ValueError(
            f"{api}: stray_paths=True is not allowed with device='mmap'; the reduced model forms the "
            "image class alone (the false images need the renderer, airr.render_midair)."
        )
    a_val = check_positive(api, "a", a)
    c_val = check_positive(api, "c_mm", c_mm)
    check_unit_interval(api, "mu", mu)
    if scene.diffraction:
        check_diffraction_a(api, a_val, scene.k_lobes)
    number(f"{api}: oversample", oversample, integer=True, ge=1, allow_none=True)
    if source is not None:
        if not isinstance(source, torch.Tensor):
            raise ValueError(f"{api}: source must be a torch.Tensor; got {type(source).__name__}.")
        if source.dim() != 2 or min(source.shape) < 1:
            raise ValueError(
                f"{api}: source of shape {tuple(source.shape)} is not allowed; allowed: a "
                "2-D (H, W) tensor of texels covering the display."
            )
    elif scene.source_image is not None:
        raise ValueError(
            f"{api}: scene.source_image={scene.source_image!r} is set; pass its texels as "
            "source= (the reduced model only builds the slanted edge itself)."
        )
    dtype, device = pick_dtype_device(a, c_mm, mu, source)
    if source is None:
        src = shared_default_source(scene, dtype, device)  # read only
    else:
        src = source.to(dtype=dtype, device=device)

    res = scene.resolution
    reach = psf_reach_mm(scene, a_val, c_val)
    if oversample is None:
        oversample = auto_oversample(scene, reach)
    q = scene.pixel_pitch_mm / oversample
    n_roi = res * oversample
    n_pad = int(math.ceil(reach / q)) + 1 if reach > 0 else 0
    n = fast_fft_length(n_roi + 2 * n_pad)
    if n > MAX_GRID_CELLS:
        raise ValueError(
            f"{api}: the PSF reaches {reach:.4g} mm (a={a_val!r}, c_mm={c_val!r}, "
            f"R={scene.path_length_mm!r} mm), which needs a {n}² grid at oversample="
            f"{oversample}; allowed: at most {MAX_GRID_CELLS} cells per side (raise a, lower "
            "k_lobes or oversample)."
        )
    lo = -0.5 * scene.image_size_mm - n_pad * q
    g = box_average_bilinear(src, scene.display_size_mm, lo, q, n)

    if scene.diffraction or scene.ray_shift:
        a_t = as_tensor(a, dtype, device).reshape(())
        c_t = as_tensor(c_mm, dtype, device).reshape(())
        transfer = _grid_transfer(n, q, a_t, c_t, scene, dtype, device)
        g = torch.fft.irfft2(torch.fft.rfft2(g) * transfer, s=(n, n))
    roi = g[n_pad : n_pad + n_roi, n_pad : n_pad + n_roi]
    pixels = roi.reshape(res, oversample, res, oversample).mean(dim=(1, 3))
    mu_t = as_tensor(mu, dtype, device).reshape(())
    if scene.device == "mmap":
        return pixels * mmap_gain_map(scene, mu_t, dtype=dtype, device=device)
    return pixels * retro_gain_map(scene, mu_t, dtype=dtype, device=device)


def _grid_transfer(n: int, q: float, a_t: torch.Tensor, c_t: torch.Tensor, scene: SceneConfig,
                   dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """T_psf on the ``n``² grid of cell ``q`` (step 3); remembered for a and c_mm without
    gradients, since on a large grid it is most of a render (docs/benchmarks.md) and
    a caller that varies only the source (a precompensation) asks for the same one each time.
    A value that carries a derivative (autograd, or a forward-mode dual of the Cramer-Rao
    bound) is never served from the cache."""
    if not (_plain(a_t) and _plain(c_t)):
        return _transfer_on_grid(n, q, a_t, c_t, scene, dtype, device)
    key = (n, q, float(a_t), float(c_t), scene.key(), dtype, device)
    return _TRANSFERS.get_or_build(key, lambda: _transfer_on_grid(n, q, a_t, c_t, scene, dtype, device))


def _plain(t: torch.Tensor) -> bool:
    """No derivative rides on ``t``: no autograd graph and no forward-mode tangent."""
    return not t.requires_grad and fwAD.unpack_dual(t).tangent is None


def _transfer_on_grid(n, q, a_t, c_t, scene, dtype, device) -> torch.Tensor:
    fx = torch.fft.rfftfreq(n, d=q, dtype=dtype, device=device)[None, :]
    fy = -torch.fft.fftfreq(n, d=q, dtype=dtype, device=device)[:, None]
    if scene.device == "mmap":
        return mmap_transfer(fx, fy, a_t, c_t, scene)
    return _psf_transfer(fx, fy, a_t, c_t, scene, scene.k_lobes)


#: Transfers of :func:`_grid_transfer` by grid, parameters and scene (the newest two).
_TRANSFERS: LRUCache[torch.Tensor] = LRUCache(2)


class AnalyticRenderer(RetroreflectorParameters):
    """The reduced model as a module holding (a, c_mm, mu) as positive parameters.

    Parametrisation: ``log_a`` and ``log_c_mm`` (a, c > 0), ``logit_mu`` (0 < mu < 1). The
    plain values are the properties :attr:`a`, :attr:`c_mm`, :attr:`mu` (differentiable
    tensors). ``forward`` is :func:`render_midair_analytic` with them.

    Args:
        a: initial diffraction parameter (1/rad), > 0.
        c_mm: initial corner size (mm), > 0.
        mu: initial retroreflectance, 0 < mu < 1 (the logit needs an open interval).
        oversample: cells per pixel side (see :func:`render_midair_analytic`).
        dtype: parameter dtype (the render follows it).
    """

    def __init__(
        self,
        a: float,
        c_mm: float,
        mu: float,
        *,
        oversample: int | None = None,
        dtype: torch.dtype = torch.float32,
    ) -> None:
        super().__init__(a, c_mm, mu, api="airr.reduced.AnalyticRenderer()", dtype=dtype)
        self.oversample = None if oversample is None else int(oversample)

    def forward(self, scene: SceneConfig, source: torch.Tensor | None = None) -> torch.Tensor:
        """(resolution, resolution) mid-air image; see :func:`render_midair_analytic`."""
        return render_midair_analytic(
            scene, self.a, self.c_mm, self.mu, source=source, oversample=self.oversample
        )

    def extra_repr(self) -> str:
        return (
            f"a={float(self.a):.6g}, c_mm={float(self.c_mm):.6g}, mu={float(self.mu):.6g}, "
            f"oversample={self.oversample or 'auto'}"
        )


__all__ = [
    "AUTO_GRID_CELLS",
    "AUTO_OVERSAMPLE_RANGE",
    "MAX_GRID_CELLS",
    "AnalyticRenderer",
    "auto_oversample",
    "psf_reach_mm",
    "render_midair_analytic",
]
