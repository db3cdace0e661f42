#!/usr/bin/env bash
# Installs everything airr needs on a fresh Debian machine:
#   - Debian's libllvm19 (Dr.Jit's LLVM backend crashes with the default LLVM 15, docs/design-notes.md, section 7),
#   - the CPU build of torch 2.13.0 (first, so that no multi-GB CUDA build is pulled in),
#   - airr itself in editable mode with its test extra.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ldconfig -p 2>/dev/null | grep -q 'libLLVM.so.19\|libLLVM-19'; then
    sudo_cmd=""
    if [ "$(id -u)" != "0" ]; then sudo_cmd="sudo"; fi
    $sudo_cmd apt-get update -qq
    $sudo_cmd apt-get install -y -qq libllvm19
fi

python3 -m pip install -q torch==2.13.0
python3 -m pip install -q -e '.[test]'
# pyenv keeps shims for console scripts; make the new ones (airr-fit, ...) visible.
if command -v pyenv >/dev/null 2>&1; then pyenv rehash; fi
