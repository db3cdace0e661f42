#!/usr/bin/env bash
# Checks that airr works as an installed package, not only from its checkout:
#   1. builds a wheel from a clean copy of the tree (no stale build/ files can slip in),
#   2. checks that every file under conf/ and data/ (but data/benchmarks) is in it,
#   3. installs it with --no-deps into a fresh virtual environment that sees this machine's
#      site packages (torch, mitsuba and the rest need no download),
#   4. from a folder outside the checkout: imports airr from the venv (not the checkout or an
#      editable install), renders a 16 x 16 px, 4-spp mid-air image (the bundled ray-shift
#      tables), reads the bundled dataset, runs airr-fit --help, and airr-synth on a 16 x 16 px,
#      4-spp, one-distance dataset from its default truth file (conf/truth/default.yaml).
# Usage: bash scripts/check_wheel.sh   (about a minute; CI runs it from .ci/run)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
work="$(mktemp -d "${TMPDIR:-/tmp}/airr-wheel.XXXXXX")"
trap 'rm -rf "$work"' EXIT
unset PYTHONPATH  # the installed package only
t0=$SECONDS

mkdir -p "$work/src" "$work/dist" "$work/run"
tar -C "$repo" --exclude=./.git --exclude=./build --exclude='*.egg-info' --exclude=./test-artifacts \
    --exclude=./outputs --exclude=./multirun --exclude=__pycache__ -cf - . | tar -C "$work/src" -xf -
# Build with this machine's setuptools where it can make wheels by itself (>= 70.1), with no
# download; else let pip fetch a build environment (pyproject.toml's build-system).
isolation="--no-build-isolation"
python3 -c 'import setuptools, sys; sys.exit(tuple(map(int, setuptools.__version__.split(".")[:2])) < (70, 1))' \
    2>/dev/null || isolation=""
python3 -m pip wheel -q --no-deps $isolation "$work/src" -w "$work/dist"
wheel="$(ls "$work"/dist/airr-*.whl)"
echo "check_wheel: built $(basename "$wheel")"

python3 - "$wheel" "$repo" <<'EOF'
import pathlib, sys, zipfile
wheel, repo = sys.argv[1], pathlib.Path(sys.argv[2])
names = set(zipfile.ZipFile(wheel).namelist())
want = sorted(
    "airr/_share/" + p.relative_to(repo).as_posix()
    for top in ("conf", "data") for p in (repo / top).rglob("*")
    if p.is_file() and not any(x.startswith(".") or x == "__pycache__" for x in p.relative_to(repo).parts)
    and p.relative_to(repo).parts[:2] != ("data", "benchmarks")
)
missing = [w for w in want if w not in names]
extra = [n for n in names if n.startswith("airr/_share/data/benchmarks/")]
if missing or extra:
    sys.exit(f"check_wheel: the wheel lacks {missing[:5]} ({len(missing)} files) / has {extra[:5]}")
print(f"check_wheel: the wheel has all {len(want)} files of conf/ and data/ (data/benchmarks left out)")
EOF

python3 -m venv --system-site-packages "$work/venv"
"$work/venv/bin/python" -m pip install -q --no-deps --no-index "$wheel"

cd "$work/run"
"$work/venv/bin/python" - "$work/venv" <<'EOF'
import pathlib, sys
import airr
from airr._resources import checkout_root, conf_dir, data_path
venv = pathlib.Path(sys.argv[1]).resolve()
where = pathlib.Path(airr.__file__).resolve()
if venv not in where.parents:
    sys.exit(f"check_wheel: imported airr from {where}, not from the venv {venv}")
assert checkout_root() is None and venv in conf_dir().parents, conf_dir()
airr.ensure_variant()
img = airr.render_midair(airr.SceneConfig(resolution=16), a=600.0, c_mm=0.5, mu=0.8, spp=4, seed=1)
if tuple(img.shape) != (16, 16) or not bool((img > 0).any()) or not bool(img.isfinite().all()):
    sys.exit(f"check_wheel: the tiny render is wrong: shape {tuple(img.shape)}, max {float(img.max())}")
from airr.fit.data import load_fit_data
data = load_fit_data(None)
print(f"check_wheel: airr from {where.parent}; rendered 16^2 px at 4 spp (mean {float(img.mean()):.4f}); "
      f"bundled dataset {data_path('synthetic')} has {len(data.observations)} captures")
EOF
"$work/venv/bin/airr-fit" --help > "$work/fit_help.txt"
grep -q "airr-fit" "$work/fit_help.txt" || { echo "check_wheel: airr-fit --help printed no usage"; exit 1; }
"$work/venv/bin/airr-synth" out=ds spp=4 texture_resolution=256 scene.resolution=16 'distances_mm=[50]' \
    'angles_deg=[0]' > "$work/synth.txt"
test -f ds/manifest.yaml || { echo "check_wheel: airr-synth wrote no dataset"; cat "$work/synth.txt"; exit 1; }
echo "check_wheel: airr-fit --help and a tiny airr-synth ran from $work/run; passed in $((SECONDS - t0)) s"
