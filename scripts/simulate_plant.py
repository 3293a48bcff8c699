#!/usr/bin/env python3
"""Simulate the biped plant FMU alone with fmpy; write a CSV and a plot.

With zero joint torques the robot starts from the paper's zero-velocity stance
(swing knee flexed) and falls: the run shows the hybrid phases, the energy
(constant until the first impact) and how the fall is reported.
"""
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import simulate_fmu  # noqa: E402
from fmpy.util import write_csv  # noqa: E402

OUTPUTS = (
    [f"q[{i}]" for i in range(1, 7)]
    + [f"qd[{i}]" for i in range(1, 7)]
    + ["phase", "step", "fallen", "failure", "E", "fri", "grf_t", "grf_n", "hip_y", "hip_z", "com_y", "com_z", "t_event"]
)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default="target/fmu/biped_plant.fmu")
    ap.add_argument("--out", default="out")
    ap.add_argument("--stop", type=float, default=2.0)
    ap.add_argument("--step", type=float, default=1e-3, help="communication step (s)")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="start value, e.g. phi=0")
    args = ap.parse_args()
    start_values = {}
    for kv in args.set:
        k, v = kv.split("=", 1)
        start_values[k] = float(v)

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = simulate_fmu(
        args.fmu,
        stop_time=args.stop,
        output_interval=args.step,
        output=OUTPUTS,
        start_values=start_values,
    )
    csv = out / "plant.csv"
    write_csv(str(csv), res)

    t = res["time"]
    fig, ax = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    for i in range(1, 7):
        ax[0].plot(t, res[f"q[{i}]"], label=f"q{i}")
        ax[1].plot(t, res[f"qd[{i}]"], label=f"qd{i}")
    ax[0].set_ylabel("q (rad)")
    ax[1].set_ylabel("qd (rad/s)")
    ax[2].plot(t, res["E"], "k")
    ax[2].set_ylabel("E (J)")
    ax[3].plot(t, res["hip_z"], label="hip z (m)")
    ax[3].step(t, res["phase"], where="post", label="phase")
    ax[3].set_ylabel("hip z, phase")
    ax[3].set_xlabel("t (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8, ncol=3)
    fallen = bool(res["fallen"][-1])
    ax[0].set_title(
        f"biped_plant, zero torques: {'fell' if fallen else 'standing'} at t = {t[-1]:.4f} s "
        f"(failure code {int(res['failure'][-1])}), steps = {int(res['step'][-1])}"
    )
    fig.tight_layout()
    png = out / "plant.png"
    fig.savefig(png, dpi=110)
    e = res["E"]
    first_event = np.argmax(res["t_event"] > 0) if np.any(res["t_event"] > 0) else len(t)
    drift = np.max(np.abs(e[:first_event] - e[0])) / abs(e[0]) if first_event > 1 else 0.0
    print(f"wrote {csv} and {png}")
    print(f"t_end = {t[-1]:.6f} s, fallen = {fallen}, failure = {int(res['failure'][-1])}, steps = {int(res['step'][-1])}")
    print(f"relative energy drift before the first event: {drift:.2e}")


if __name__ == "__main__":
    main()
