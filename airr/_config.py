"""Config nodes to dataclasses (shared by SceneConfig and ModelSetting)."""
from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

T = TypeVar("T")


def dataclass_from_mapping(cls: type[T], mapping: Any, api: str) -> T:
    """``cls(**mapping)`` from a dict or an OmegaConf node, refusing unknown keys.

    Raises:
        ValueError: ``"{api}: unknown field(s) ...; known: ..."`` (the caller validates values).
    """
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(mapping, DictConfig):
            mapping = OmegaConf.to_container(mapping, resolve=True)
    except ImportError:  # pragma: no cover - omegaconf is a dependency
        pass
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(mapping) - names)
    if unknown:
        raise ValueError(f"{api}: unknown field(s) {', '.join(unknown)}; known: {', '.join(sorted(names))}.")
    return cls(**mapping)
