"""Config nodes to dataclasses (shared by SceneConfig and ModelSetting), and the unknown-key
check of the YAML files airr reads (a dataset's manifest, an ingest's captures file)."""
from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Iterable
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


def unknown_key(mapping: Iterable[Any], allowed: Iterable[str], what: str = "key") -> str | None:
    """The text that reports the first key of ``mapping`` not in ``allowed``, or None if none.

    The text is ``"unknown {what} 'x' (did you mean 'y'?); allowed: a, b"`` (the hint only
    where a close match exists); the caller puts its own file and location in front.
    """
    allowed = tuple(allowed)
    for key in mapping:
        if key not in allowed:
            near = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            return f"unknown {what} {key!r}{hint}; allowed: {', '.join(allowed)}"
    return None
