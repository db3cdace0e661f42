"""Helpers of the fit's tests: running ``python -m airr.fit`` in a subprocess, datasets."""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys

import yaml

REPO = pathlib.Path(__file__).resolve().parents[2]
BUNDLED = REPO / "data" / "synthetic"


def run_cli(module: str, args: list[str], cwd: pathlib.Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m <module> args`` with this source tree first on the path (not an installed one)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout
    )


def run_fit(args: list[str], cwd: pathlib.Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return run_cli("airr.fit", args, cwd, timeout)


def stderr_lines(proc: subprocess.CompletedProcess) -> list[str]:
    return [ln for ln in proc.stderr.splitlines() if ln.strip()]


def copy_dataset(dst: pathlib.Path) -> pathlib.Path:
    shutil.copytree(BUNDLED, dst)
    return dst


def edit_manifest(root: pathlib.Path, edit) -> None:
    path = root / "manifest.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc)
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def read_results(folder: pathlib.Path) -> dict:
    return json.loads((folder / "results.json").read_text())
