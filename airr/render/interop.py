"""The one boundary between torch and Dr.Jit (STYLE.md: "one boundary").

:class:`CompiledScene` holds a loaded Mitsuba scene for one :class:`SceneConfig` and renders
it as a torch op through ``dr.wrap``: the sheet parameters (and, optionally, the source
texture) arrive as torch tensors, are written into the scene's plugins as Dr.Jit arrays, the
integrator renders with the AD graph kept (``evaluate=False``), and the image goes back to
torch. Gradients flow from torch through that graph to a, c_mm, mu and the source pixels.

Validation and defaults live in :mod:`airr.render.api`; this module trusts its input.
"""
from __future__ import annotations

import threading

import drjit as dr
import mitsuba as mi
import numpy as np
import torch

from airr._cache import LRUCache, register_cache
from airr.scene import SceneConfig
from airr.render.variant import ensure_variant

ensure_variant()

from airr.render.mitsuba_scene import _EDGE_CACHE_SIZE, _edge_source_key, scene_dict  # noqa: E402

_SOURCE_KEY = "source.emitter.radiance.data"
#: The slanted-edge display's texture as Dr.Jit holds it, one per display (the key of
#: :func:`airr.render.mitsuba_scene.source_array`): every loaded scene that shows that display
#: reads the same tensor instead of a copy of its own (a fit's 14 scenes each held the 4096^2
#: texture, 64 MB apiece; docs/benchmarks.md, "Memory").
_EDGE_TEXTURES: LRUCache = LRUCache(_EDGE_CACHE_SIZE)
_TEXTURE_LOCK = threading.Lock()  # a fit's worker threads load scenes at once


class CompiledScene:
    """A loaded Mitsuba scene for one config, rendered as a differentiable torch op.

    Built either with the config's own source (``source_shape=None``; renders take no
    source) or for caller-supplied sources of one shape (every render passes one).
    """

    def __init__(self, cfg: SceneConfig, *, direct_view: bool = False, source_shape=None) -> None:
        src = None
        if source_shape is not None:
            src = np.zeros(source_shape, dtype=np.float32)
        share = _edge_source_key(cfg) if source_shape is None and not cfg.source_image else None
        with _TEXTURE_LOCK:
            shared = None if share is None else _EDGE_TEXTURES.get(share)
        if shared is not None:
            src = np.zeros((2, 2), dtype=np.float32)  # a placeholder: the shared texture replaces it
        self.cfg = cfg
        self.scene = mi.load_dict(scene_dict(cfg, source=src, direct_view=direct_view))
        self.integrator = self.scene.integrator()
        self.sensor = self.scene.sensors()[0]
        self.params = mi.traverse(self.scene)
        device_id = "plate" if cfg.device == "mmap" else "sheet"  # the shape whose BSDF holds a, c_mm, mu
        self.bsdf = [s for s in self.scene.shapes() if s.id() == device_id][0].bsdf()
        if shared is not None:
            self.params[_SOURCE_KEY] = shared
            self.params.update()
        elif share is not None:
            with _TEXTURE_LOCK:
                _EDGE_TEXTURES.put(share, self.params[_SOURCE_KEY])
        self.source_shape = tuple(self.params[_SOURCE_KEY].shape[:2])
        self._lock = threading.Lock()

    def _set_parameters(self, a, c_mm, mu) -> None:
        for name, value in (("a", a), ("c_mm", c_mm), ("mu", mu)):
            v = mi.Float(value.array) if isinstance(value, mi.TensorXf) else mi.Float(value)
            dr.make_opaque(v)
            if dr.grad_enabled(v):
                # Read through an identity gather: its adjoint is a scatter-add to distinct
                # lanes, a side effect of the one backward kernel (reading the three leaves'
                # gradients directly would evaluate one kernel per parameter).
                v = dr.gather(mi.Float, v, dr.arange(mi.UInt32, dr.width(v)))
            setattr(self.bsdf, name, v)

    def _set_source(self, source) -> None:
        if source is not None:
            self.params[_SOURCE_KEY] = source
            self.params.update()

    def _render_dr(self, a, c_mm, mu, source, spp, seed):
        self._set_parameters(a, c_mm, mu)
        self._set_source(source)
        try:
            img = self.integrator.render(
                self.scene, self.sensor, seed=seed, spp=spp, develop=True, evaluate=False
            )
        finally:
            # The cached scene must not keep AD variables alive: the output holds what the
            # backward pass needs, and an attached parameter left in the plugin would
            # outlive Dr.Jit at interpreter exit (a segfault when no backward ran).
            for name in ("a", "c_mm", "mu"):
                v = mi.Float(dr.detach(getattr(self.bsdf, name))[0] if dr.width(getattr(self.bsdf, name)) > 1 else dr.detach(getattr(self.bsdf, name)))
                dr.make_opaque(v)
                setattr(self.bsdf, name, v)
        h, w = img.shape[0], img.shape[1]
        return mi.TensorXf(img.array, (h, w))

    def render(
        self,
        a: torch.Tensor,
        c_mm: torch.Tensor,
        mu: torch.Tensor,
        *,
        spp: int,
        seed: int,
        source: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Renders (resolution, resolution) float32; differentiable in the tensor inputs.

        Args:
            a, c_mm, mu: float32 scalar tensors (0-d).
            spp, seed: samples per pixel and Monte Carlo seed.
            source: optional float32 (H, W) source in mid-air-image layout (row 0 at +y);
                it must have this scene's source shape.
        """
        if torch.is_grad_enabled() and any(t.requires_grad for t in (a, c_mm, mu)):
            # One value per path (lane), made here in torch: the adjoint of each parameter
            # comes back per lane and torch's expand-backward sums it in a fixed order. A
            # scalar broadcast in Dr.Jit would end the backward kernel with a reduction per
            # parameter (one full recomputation each); a gather from one value makes the
            # adjoint a scatter-add whose atomic order, and so whose last digits, change
            # from run to run (at 64 px^2 x 1024 spp: the 4th-5th digit of d/dc).
            width = self.cfg.resolution * self.cfg.resolution * spp
            a, c_mm, mu = (t.reshape(1).expand(width).contiguous() for t in (a, c_mm, mu))
        with self._lock:
            if source is None:
                return _wrapped_plain(self, a, c_mm, mu, spp=spp, seed=seed)
            # Mitsuba's texture rows run along +y from row 0: flip (differentiably)
            tex = torch.flip(source, dims=(0,)).unsqueeze(-1).contiguous()
            return _wrapped_source(self, a, c_mm, mu, tex, spp=spp, seed=seed)


@dr.wrap(source="torch", target="drjit")
def _wrapped_plain(compiled, a, c_mm, mu, spp, seed):
    return compiled._render_dr(a, c_mm, mu, None, spp, seed)


@dr.wrap(source="torch", target="drjit")
def _wrapped_source(compiled, a, c_mm, mu, tex, spp, seed):
    return compiled._render_dr(a, c_mm, mu, tex, spp, seed)


def _load_key(cfg: SceneConfig) -> tuple:
    """The config fields a loaded scene depends on: all but ``spp`` and ``seed``, which every
    render passes to the integrator (its sampler is forked with them), so a fit's fit-spp,
    reference-spp and other-seed renders of one capture share one loaded scene."""
    return cfg.replace(spp=1, seed=0).key()


class _SceneCache:
    """Loaded scenes by config (:func:`_load_key`). Loading compiles nothing by itself but
    builds the source texture (shared, :func:`airr.render.mitsuba_scene.source_array`) and
    copies it into the scene; the size holds a whole fit's scenes (every 0-degree distance,
    every oblique angle and their direct views) so none is loaded twice.

    The policy is :class:`airr._cache.LRUCache`'s; this class adds the key and a lock, as
    a fit's worker threads ask for scenes at once. A loaded scene is shared, not copied (a
    copy would be a second load); its own lock serialises the renders that write their
    parameters into it. This lock is not held while a scene loads, so two threads that
    miss one key may both load it; the later one is kept.
    """

    def __init__(self, size: int = 24) -> None:
        self._scenes: LRUCache[CompiledScene] = LRUCache(size, register=False)
        self._lock = threading.Lock()

    @property
    def size(self) -> int:
        """The most loaded scenes kept."""
        return self._scenes.size

    def get(self, cfg: SceneConfig, *, direct_view: bool = False, source_shape=None) -> CompiledScene:
        key = (_load_key(cfg), direct_view, source_shape)
        with self._lock:
            hit = self._scenes.get(key)
        if hit is not None:
            return hit
        compiled = CompiledScene(cfg, direct_view=direct_view, source_shape=source_shape)
        with self._lock:
            self._scenes.put(key, compiled)
        return compiled

    def clear(self) -> None:
        with self._lock:
            self._scenes.clear()

    def __len__(self) -> int:
        """How many loaded scenes are kept."""
        with self._lock:
            return len(self._scenes)


SCENES = _SceneCache()
register_cache(SCENES.clear)
