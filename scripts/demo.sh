#!/usr/bin/env bash
# The main job: build the FMUs, run the closed-loop walk (plant FMU + controller FMU
# stepped by the Rust engine through `biped`) and write its CSV, JSON summary and plots to
# out/; then the plant alone (zero-torque fall, and a PD written in Python) with fmpy.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo xtask fmu
mkdir -p out
cargo run --quiet --release -p biped -- simulate --stop 10 --out out/walk.csv --plot out --json > out/walk.json
echo "closed-loop walk: out/walk.json, out/walk.csv, out/joints.svg, out/phase_planes.svg, out/stick.svg"
.venv/bin/python - <<'PY'
import json
s = json.load(open("out/walk.json"))
print(f"  steps = {s['steps']}, fallen = {s['fallen']}, t_end = {s['t_end']} s, "
      f"mean period = {s['period_mean']:.4f} s, mean speed = {s['mean_speed']:.3f} m/s")
PY
.venv/bin/python scripts/simulate_plant.py --fmu target/fmu/biped_plant.fmu --out out "$@"
