"""Where airr finds the files it ships: the Hydra configs (``conf/``) and data (``data/``).

Every lookup of a bundled file goes through this module, so that the same code works in
two layouts:

- **a checkout** (also an editable install, ``pip install -e .``): the repository's own
  ``conf/`` and ``data/``, next to the ``airr`` package directory;
- **an installed wheel** (``pip install .``): copies of both inside the package, at
  ``airr/_share/conf`` and ``airr/_share/data`` (``setup.py`` maps the two folders there
  and takes every file in them, except the measured results in ``data/benchmarks``).

Both layouts have the same shape under their root (``conf/...``, ``data/...``), so a path
written relative to the repository root, such as the default truth file
``conf/truth/default.yaml``, names the same file in either (:func:`resource_path`).
The installed copy wins where both exist, i.e. the layout of the ``airr`` that was imported.
"""
from __future__ import annotations

import importlib.resources
import pathlib

__all__ = ["CONF_DIR", "checkout_root", "conf_dir", "data_path", "resource_path", "share_root"]

#: The folder inside the installed package that holds ``conf/`` and ``data/``.
SHARE_DIR = "_share"
#: The top-level folders this module resolves.
_TOPS = ("conf", "data")


def _package_dir() -> pathlib.Path:
    """The directory of the imported ``airr`` package, as a filesystem path."""
    root = importlib.resources.files("airr")
    if not isinstance(root, pathlib.Path):  # a zip import: Hydra and NumPy need real files
        raise RuntimeError(f"airr: the package is imported from {str(root)!r}, not a folder; install it unpacked.")
    return root


def share_root() -> pathlib.Path:
    """The folder that holds ``conf/`` and ``data/``: ``airr/_share`` in an installed
    package, else the checkout's root (the parent of the ``airr`` package).

    Raises:
        RuntimeError: neither holds ``conf/`` (an install without its package data).
    """
    pkg = _package_dir()
    for root in (pkg / SHARE_DIR, pkg.parent):
        if (root / "conf").is_dir():
            return root
    raise RuntimeError(
        f"airr: bundled files not found: no 'conf' folder in {str(pkg / SHARE_DIR)!r} (an installed package) "
        f"or {str(pkg.parent)!r} (a checkout); reinstall airr from its source tree."
    )


def checkout_root() -> pathlib.Path | None:
    """The repository root when airr runs from a checkout (or an editable install); None for
    an installed package (whose folder may sit inside some other repository)."""
    pkg = _package_dir()
    return pkg.parent if share_root() == pkg.parent else None


def conf_dir() -> pathlib.Path:
    """The Hydra config folder (``conf/``: ``fit.yaml``, ``synth.yaml``, ``bench.yaml``, groups)."""
    return share_root() / "conf"


def data_path(*parts: str) -> pathlib.Path:
    """A path under the bundled ``data/`` folder, e.g. ``data_path("synthetic")``.

    Exists or not: the caller reports a missing file in its own words.
    """
    return share_root().joinpath("data", *parts)


def resource_path(relative: str | pathlib.PurePath) -> pathlib.Path:
    """A path written relative to the repository root (``conf/truth/default.yaml``,
    ``data/synthetic``) in the layout in use.

    Raises:
        ValueError: ``relative`` is absolute or does not start with ``conf/`` or ``data/``.
    """
    rel = pathlib.PurePath(relative)
    if rel.is_absolute() or not rel.parts or rel.parts[0] not in _TOPS:
        raise ValueError(
            f"airr._resources.resource_path(): {str(relative)!r} is not a path under conf/ or data/ "
            "relative to the repository root."
        )
    return share_root() / rel


#: :func:`conf_dir` at import time (Hydra's ``config_path`` needs it when a module is defined).
CONF_DIR = conf_dir()
