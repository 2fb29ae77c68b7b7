#!/usr/bin/env bash
# Runs every check and test of invdyn: formatting, clippy (warnings are errors), then all
# unit, integration, property, allocation, CLI, bench-smoke and doc tests.
# Needs only the Rust toolchain (and, once py/ exists, python3 for its venv).
set -euo pipefail
cd "$(dirname "$0")"

echo "== cargo fmt --check"
cargo fmt --all -- --check

echo "== cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings

echo "== cargo test (all targets)"
cargo test --workspace --all-targets

echo "== cargo test (doc tests)"
cargo test --workspace --doc
