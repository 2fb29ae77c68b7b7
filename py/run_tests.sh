#!/usr/bin/env bash
# Builds the Python package `invdyn` into a venv (py/.venv, made once) with
# `maturin develop` and runs its pytest tests. Exits non-zero on any failure; pytest's
# summary line is the last thing printed. Needs python3 and the Rust toolchain; reaches
# only PyPI (maturin, numpy, pytest, matplotlib) and crates.io. The extension is built
# with --release: the tests run quick experiments, which take minutes unoptimised.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
# What the venv must hold; a change re-runs the install.
requirements=("maturin>=1.16,<2" "numpy" "pytest" "matplotlib")
stamp="$venv/.invdyn-requirements"

if ! "$venv/bin/python" -c "" 2>/dev/null; then
    echo "== creating $venv"
    rm -rf "$venv"
    python3 -m venv "$venv"
fi
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "${requirements[*]}" ] || [ ! -x "$venv/bin/maturin" ]; then
    echo "== pip install ${requirements[*]}"
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "${requirements[@]}"
    echo "${requirements[*]}" > "$stamp"
fi

export VIRTUAL_ENV="$venv"
export PATH="$venv/bin:$PATH"
unset CONDA_PREFIX

echo "== maturin develop --release"
(cd "$here" && maturin develop --release --quiet)

echo "== pytest"
cd "$here/.."
python -m pytest -q -p no:cacheprovider py/tests
