#!/usr/bin/env bash
# Runs every test: the format and lint checks first (quick to fail), then cargo test
# (workspace), the C ABI program, pytest with fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

echo "== cargo fmt --check"
cargo fmt --all --check

echo "== cargo clippy (every target, warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

echo "== cargo test"
cargo test --workspace --release --no-run 2>&1
# the FMUs from the same dependency builds (only the cdylibs compile), for the tests that load
# them, the C checks and pytest
echo "== cargo xtask fmu --all --test-features"
cargo xtask fmu --all --test-features
export BIPED_FMU_DIR="$PWD/target/fmu"
cargo test --workspace --release 2>&1
# the `biped` binary that cargo test has just built (for biped's tests/cli.rs), used by the C
# checks and by pytest (the dask sweeps' workers): building it with `cargo build -p biped`
# would compile it and its dependencies again, with other features
export BIPED_BIN="${CARGO_TARGET_DIR:-$PWD/target}/release/biped"
test -x "$BIPED_BIN"

echo "== C ABI check"
bash tests/c/run.sh

echo "== pytest (fmpy)"
.venv/bin/python -m pytest -q tests/python
