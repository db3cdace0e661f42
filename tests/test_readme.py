"""Every code block of the README runs, shrunken where it would take minutes.

Python blocks run as written in a fresh interpreter (their sizes are small already), except
the replacements listed in :data:`SHRINK`, which keep the same calls on a smaller problem.
Shell blocks: each ``airr-*`` command composes its config (``--cfg job``: a typo or an
unknown option fails here), the install script passes ``bash -n``, and the test command
collects.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys

import pytest

from tests.conftest import REPO_ROOT

README = REPO_ROOT / "README.md"

#: Replacements applied to a Python block before it runs: the same calls, a smaller problem.
SHRINK: dict[str, str] = {
    "result = airr.fit.fit(dataset)": (
        "result = airr.fit.fit(dataset, {'render': {'resolution': 32, 'spp': 8, 'reference_spp': 32, "
        "'source_spp': 8}, 'stages': {'joint': {'iterations': 2}, 'per_angle': {'iterations': 1}, "
        "'reflectance': {'max_iterations': 2}}, 'fit': {'noise_draws': 16, 'profile': False}})"
    ),
    'result.to_json("results.json")': "result.to_json()",
}


def _blocks(kind: str) -> list[str]:
    text = README.read_text()
    return re.findall(rf"```{kind}\n(.*?)```", text, flags=re.S)


def _shrink(code: str) -> str:
    for old, new in SHRINK.items():
        code = code.replace(old, new)
    return code


def test_readme_has_blocks():
    assert len(_blocks("python")) >= 3
    assert len(_blocks("bash")) >= 2


def test_readme_is_short():
    assert len(README.read_text().splitlines()) <= 150


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_python_block_runs(index, tmp_path):
    code = _shrink(_blocks("python")[index])
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, f"README python block {index} failed:\n{code}\n{proc.stderr[-3000:]}"


def _commands() -> list[list[str]]:
    out = []
    for block in _blocks("bash"):
        for line in block.splitlines():
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            for part in line.split("&&"):
                out.append(shlex.split(part))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("argv", _commands(), ids=lambda a: " ".join(a)[:60])
def test_shell_command_composes(argv, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(REPO_ROOT)}
    if argv[0] == "bash":
        cmd = ["bash", "-n", *argv[1:]]
    elif argv[:3] == ["python3", "-m", "pytest"]:
        cmd = [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
               *argv[3:], str(REPO_ROOT / "tests" / "mtf" / "test_synthetic.py")]
    elif argv[0].startswith("airr-"):
        module = {"airr-fit": "airr.fit", "airr-synth": "airr.synth", "airr-bench": "airr.bench",
                  "airr-ingest": "airr.ingest", "airr-plan": "airr.plan"}[argv[0]]
        args = [a for a in argv[1:] if a not in ("-m", "--multirun")]
        # the first value of a sweep (a,b,c); a list value [a,b] stays whole
        args = [a.split(",")[0] if "=" in a and "[" not in a else a for a in args]
        cmd = [sys.executable, "-m", module, *args, "--cfg", "job"]
    else:
        pytest.fail(f"README command {argv!r} is not covered by this test; add it here")
    cwd = REPO_ROOT if argv[0] == "bash" else tmp_path  # the script by its path; apps write nothing here
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{' '.join(argv)} failed:\n{proc.stdout[-1500:]}\n{proc.stderr[-3000:]}"
