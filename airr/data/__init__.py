"""Captures and datasets.

* :mod:`airr.data.manifest`: the documented ``manifest.yaml`` format and
  :func:`load_dataset`, which checks every field and file and decodes the images to linear
  luminance (:class:`Dataset`, :class:`Capture`, :class:`DatasetError`).
* :mod:`airr.data.images`: decoding 8/16-bit and float files (encoding, black level, scale).
* :mod:`airr.data.ingest`: ``ingest()``, real camera files + ``captures.yaml`` to a
  dataset (the ``airr-ingest`` app, :mod:`airr.ingest`); :mod:`airr.data.camera` decodes
  camera files (sRGB, linear, RAW through rawpy) and gives the thin-lens pixel pitch.
* :mod:`airr.data.synth`: :func:`synthesize`, rendering a dataset in that format from a
  ground truth (:class:`GroundTruth`) with camera effects; the ``airr-synth`` app
  (:mod:`airr.synth`) drives it.
"""
from __future__ import annotations

from airr.data.manifest import Capture, Dataset, DatasetError, load_dataset

__all__ = [
    "Capture",
    "Dataset",
    "DatasetError",
    "GroundTruth",
    "NoiseConfig",
    "load_dataset",
    "load_truth",
    "synthesize",
]


def __getattr__(name: str):
    # The synthesiser pulls in the renderer's compiled scenes; import it on first use.
    if name in ("GroundTruth", "NoiseConfig", "load_truth", "synthesize"):
        from airr.data import synth

        return getattr(synth, name)
    raise AttributeError(f"module 'airr.data' has no attribute {name!r}")
