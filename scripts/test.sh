#!/usr/bin/env bash
# Runs every test: the Rust workspace (optimised), then the Python package in a fresh venv.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --workspace
python3 -m venv .venv
.venv/bin/pip install -q --upgrade pip
.venv/bin/pip install -q ./python pytest meshio "dask[distributed]" pandas
.venv/bin/python -m pytest -q python/tests
