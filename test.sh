#!/usr/bin/env bash
# Runs every check and test of invdyn: formatting, clippy (warnings are errors), then all
# unit, integration, property, allocation, CLI, bench-smoke and doc tests, and prints the
# total as its last line ("tests: N passed, M failed").
# Needs the Rust toolchain and python3 (the wheel builds in py/.venv, made once, and is
# tested installed in a fresh venv).
set -euo pipefail
cd "$(dirname "$0")"

log=$(mktemp)
trap 'rm -f "$log"' EXIT

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings

echo "== cargo test (all targets)"
cargo test --workspace --all-targets 2>&1 | tee -a "$log"

echo "== cargo test (doc tests)"
cargo test --workspace --doc 2>&1 | tee -a "$log"

echo "== python package (wheel, fresh venv, pytest)"
bash py/run_tests.sh 2>&1 | tee -a "$log"

# Sum cargo's per-binary "test result: ok. N passed; M failed; ..." lines and pytest's
# closing "N passed[, M failed] in S s" line.
awk '/^test result:/ || / passed.* in [0-9.]+s/ || / failed.* in [0-9.]+s/ {
         for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     END { printf "tests: %d passed, %d failed\n", p, f; if (p == 0) exit 1 }' "$log"
