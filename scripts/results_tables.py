#!/usr/bin/env python3
"""Re-measures the tables of docs/results.md section 5.1 with `biped experiment`.

Usage: python3 scripts/results_tables.py [path/to/biped [GAIT]]   (default target/release/biped, lean-back:
section 5.1 is the lean-back gait's; `upright` gives the designed gait's, section 6)

Prints, as Markdown: the eq. 28 scale x C table with the phase-indexed reference (and the PD row),
the same outcomes with the time-indexed references, the basin fractions, and the zero-velocity
start (the hybrid controller's start mode against PD alone in both labellings). Every cell is one
`biped experiment ... --json` run; nothing here is a fixed figure.
"""
import json
import subprocess
import sys

BIPED = sys.argv[1] if len(sys.argv) > 1 else "target/release/biped"
GAIT = sys.argv[2] if len(sys.argv) > 2 else "lean-back"
CS = [0.15, 0.05, 0.03, 0.02]
SCALES = [1, 1.5, 2, 3, 4, 5]


def run(which, **flags):
    args = [BIPED, "experiment", which, "--json", "--gait", GAIT]
    for k, v in flags.items():
        args += ["--" + k.replace("_", "-"), str(v)]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def cell(o):
    if o["fallen"]:
        text = f"falls at {o['t_end']:.2f} s"
    elif o["steps_to_converge"] is not None:
        text = f"from step {o['steps_to_converge']}"
    else:
        text = f"walks {o['steps']} steps, off the cycle"
    if o["hinf_phases"]:
        text += f" ({o['hinf_phases']} H-inf)"
    return text


def row(label, cells):
    return f"| {label} | " + " | ".join(cells) + " |"


def disturbance_table(reference):
    print(f"\nreference = {reference}\n")
    print(row("C \\ eq. 28 x", [str(s) for s in SCALES]))
    print(row("---", ["---"] * len(SCALES)))
    pd = None
    for c in CS:
        results = [run("disturbance", scale=s, c=c, reference=reference) for s in SCALES]
        print(row(str(c), [cell(r["hybrid"]) for r in results]), flush=True)
        pd = [cell(r["pd_only"]) for r in results]
    print(row("PD alone", pd))


def main():
    for reference in ["phase", "cycle-blend", "quintic"]:
        disturbance_table(reference)
    print("\nbasin (fraction converged)\n")
    for reference in ["phase", "cycle-blend"]:
        for c in CS:
            b = run("basin", c=c, reference=reference)
            print(f"{reference} C = {c}: hybrid {b['hybrid']['fraction_converged']:.2f}, "
                  f"PD {b['pd_only']['fraction_converged']:.2f}", flush=True)
    for c in [0.15, 0.03]:
        zv = run("zero-velocity", c=c)
        print(f"\nzero velocity, C = {c}: hybrid with the start mode:", cell(zv["hybrid"]),
              "/ PD, the paper's labels:", cell(zv["pd_only"]),
              "/ PD, the start's labels:", cell(zv["pd_only_rear_stance"]),
              "| failures:", zv["hybrid"]["failure"], "/", zv["pd_only"]["failure"], "/",
              zv["pd_only_rear_stance"]["failure"])


if __name__ == "__main__":
    main()
