#!/usr/bin/env bash
# The whole test suite, as the README gives it and .ci/run calls it: the Rust tests,
# the FMU's shared library, then the Python package built from this checkout into a
# new virtual environment (`pip install ./python[test]`) and its pytest suite against
# the same build's CLI (the FMU tests drive `agvlab fmu`'s output with FMPy and
# libcosim).
#
# Needs the Rust toolchain and python3 (with venv and pip); the Python dependencies
# (maturin, numpy, pytest, gymnasium, control, fmpy, libcosimpy) come from PyPI. The
# build cache is $CARGO_TARGET_DIR (default target/), shared by both halves.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-$PWD/target}"

echo "== Rust: cargo test --release --locked"
cargo test --release --locked

echo "== FMU library: cargo test, then build --release --locked -p agvlab-fmu (agvlab fmu packs it)"
cargo test --release --locked -p agvlab-fmu
cargo build --release --locked -p agvlab-fmu

echo "== Python: a new virtual environment, pip install ./python[test]"
venv="$target/agvlab-py-venv"
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install -q --upgrade pip
CARGO_TARGET_DIR="$target" "$venv/bin/python" -m pip install -q "./python[test]"

echo "== Python: pytest python/tests"
AGVLAB_BIN="$target/release/agvlab" "$venv/bin/python" -m pytest -q python/tests
