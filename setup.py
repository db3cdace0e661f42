"""The part of the packaging that pyproject.toml cannot express (metadata lives there).

The repository keeps its Hydra configs and data at the top level (``conf/``, ``data/``); an
installed package carries them as ``airr/_share/conf`` and ``airr/_share/data``, where
``airr._resources`` finds them. Every folder under the two becomes a (data-only) package of
the wheel, found here by walking the tree at build time, so a file added under ``conf/`` or
``data/`` is packaged without editing this file. ``data/benchmarks`` (measured results and
figures, not needed to run) stays out.
"""
from __future__ import annotations

from pathlib import Path

from setuptools import find_packages, setup

HERE = Path(__file__).resolve().parent
SHARE = "airr._share"
TOPS = ("conf", "data")
EXCLUDED = (Path("data/benchmarks"),)


def _skipped(rel: Path) -> bool:
    hidden = any(part.startswith(".") or part == "__pycache__" for part in rel.parts)
    return hidden or any(rel == ex or ex in rel.parents for ex in EXCLUDED)


def share_packages(root: Path = HERE) -> tuple[list[str], dict[str, list[str]]]:
    """The data packages under ``airr._share`` for the tree at ``root`` and their file globs
    (every file that is not hidden)."""
    packages: list[str] = []
    package_data: dict[str, list[str]] = {}
    for top in TOPS:
        for folder in sorted([root / top, *(root / top).rglob("*")]):
            rel = folder.relative_to(root)
            if folder.is_dir() and not _skipped(rel):
                name = ".".join((SHARE, *rel.parts))
                packages.append(name)
                package_data[name] = ["*"]
    return packages, package_data


if __name__ == "__main__":  # setuptools runs this file as __main__; tests import share_packages
    _share, _share_data = share_packages()
    setup(
        packages=find_packages(include=["airr", "airr.*"]) + _share,
        package_dir={f"{SHARE}.{top}": top for top in TOPS},
        package_data=_share_data,
    )
