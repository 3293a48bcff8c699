#!/usr/bin/env bash
# Runs every test: the format and lint checks first (quick to fail), then cargo test
# (workspace), the C ABI program, pytest with fmpy. Every stage's wall time is printed at its end
# (docs/benchmarks.md, "CI stages").
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

# The test suite's cargo profile (Cargo.toml: release optimisation, no LTO, 16 codegen units):
# the tests, the FMUs they load, the C checks' libraries and `biped` all come from one build in it.
export BIPED_PROFILE=quick
stage_start=$SECONDS
stage() { # stage NAME: ends the previous stage (its time) and starts NAME
  echo "== [$((SECONDS - stage_start)) s] $1"
}

stage "cargo fmt --check"
cargo fmt --all --check

stage "cargo clippy (every target, warnings are errors)"
cargo clippy --workspace --all-targets -- -D warnings

stage "cargo test --no-run (profile $BIPED_PROFILE)"
cargo test --workspace --profile "$BIPED_PROFILE" --no-run 2>&1
# the FMUs from the same dependency builds (only the cdylibs compile), for the tests that load
# them, the C checks and pytest
stage "cargo xtask fmu --all --test-features --profile $BIPED_PROFILE"
cargo xtask fmu --all --test-features --profile "$BIPED_PROFILE"
export BIPED_FMU_DIR="$PWD/target/fmu"
stage "cargo test (profile $BIPED_PROFILE)"
cargo test --workspace --profile "$BIPED_PROFILE" 2>&1
# the `biped` binary that cargo test has just built (for biped's tests/cli.rs), used by the C
# checks and by pytest (the dask sweeps' workers): building it with `cargo build -p biped`
# would compile it and its dependencies again, with other features
export BIPED_BIN="${CARGO_TARGET_DIR:-$PWD/target}/$BIPED_PROFILE/biped"
test -x "$BIPED_BIN"

stage "C ABI check"
bash tests/c/run.sh

stage "pytest (fmpy)"
.venv/bin/python -m pytest -q tests/python
stage "done"
