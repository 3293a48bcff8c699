#!/usr/bin/env bash
# The main job: build the FMUs and simulate the plant, writing a CSV and plots to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo xtask fmu
mkdir -p out
.venv/bin/python scripts/simulate_plant.py --fmu target/fmu/biped_plant.fmu --out out "$@"
