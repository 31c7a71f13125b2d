#!/usr/bin/env bash
# Runs every test: the layering, formatting and lint checks, the Rust workspace (optimised),
# then the Python package in a fresh venv.
set -euo pipefail
cd "$(dirname "$0")/.."
# the core's modules import only the layers below them (docs/architecture.md)
python3 scripts/check_layers.py
cargo fmt --all --check
cargo clippy --release --workspace --all-targets -- -D warnings
cargo test --release --workspace
python3 -m venv .venv
.venv/bin/pip install -q --upgrade pip
.venv/bin/pip install -q "./python[test]"
.venv/bin/python -m pytest -q python/tests
