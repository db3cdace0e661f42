"""Model selection: the model's knobs as config, and ``model=auto``.

* :class:`ModelSetting` (its terms are :class:`airr.scene.ModelTerms`; the fit's
  ``conf/model`` schema is it less spp and resolution), :func:`render` (one setting,
  dispatched to the renderer or the analytic model);
* :func:`select_model` -> :class:`ModelChoice`: the cheapest setting whose MTF error against
  a high-fidelity reference stays under a tolerance, with the sentence saying why.
"""
from __future__ import annotations

from airr.model.settings import CONFIG_KINDS, KINDS, ModelSetting, render, setting_from_mapping
from airr.model.select import (
    CandidateResult,
    ModelChoice,
    ReferenceMTF,
    default_candidates,
    measure_mtf,
    measure_reference,
    measure_references,
    mtf_error,
    reference_setting,
    resolve_setting,
    select_model,
)

__all__ = [
    "CONFIG_KINDS",
    "KINDS",
    "CandidateResult",
    "ModelChoice",
    "ModelSetting",
    "ReferenceMTF",
    "default_candidates",
    "measure_mtf",
    "measure_reference",
    "measure_references",
    "mtf_error",
    "reference_setting",
    "render",
    "resolve_setting",
    "select_model",
    "setting_from_mapping",
]
