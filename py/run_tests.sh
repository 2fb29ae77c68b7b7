#!/usr/bin/env bash
# Tests the Python package the way a user gets it: builds the wheel with
# `maturin build --release` (in a build venv, py/.venv, made once), checks it (one abi3
# wheel, stripped extension, size), installs it into a FRESH venv with pip (binary only,
# no Rust toolchain on PATH) and runs the pytest tests against that installed package.
# Exits non-zero on any failure; pytest's summary line is the last thing printed.
# Reaches only PyPI (maturin, numpy, pytest, matplotlib, mcap) and crates.io.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/.." && pwd)"
venv="$here/.venv"
# What the build venv must hold; a change re-runs the install.
requirements=("maturin>=1.16,<2")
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

dist="$repo/target/wheels-test"
rm -rf "$dist"
echo "== maturin build --release"
(cd "$here" && "$venv/bin/maturin" build --release --quiet --out "$dist")
"$venv/bin/python" "$here/check_wheel.py" "$dist"
wheel="$(ls "$dist"/invdyn-*.whl)"

scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
echo "== fresh venv, pip install $(basename "$wheel")[test] (no Rust on PATH)"
python3 -m venv "$scratch/venv"
py="$scratch/venv/bin/python"
env PATH="$scratch/venv/bin:/usr/bin:/bin" "$py" -m pip install --quiet --disable-pip-version-check \
    --only-binary :all: "$wheel[test]"
# The tests must import the installed package, not the source tree.
where="$(cd "$repo" && "$py" -c 'import invdyn; print(invdyn.__file__)')"
case "$where" in
    "$scratch/venv/"*) echo "invdyn imported from $where" ;;
    *) echo "error: invdyn imported from $where, not from the installed wheel" >&2; exit 1 ;;
esac

echo "== pytest (installed wheel)"
cd "$repo"
"$py" -m pytest -q -p no:cacheprovider py/tests
