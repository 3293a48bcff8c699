#!/usr/bin/env python3
"""Simulate the biped plant FMU with fmpy; write CSVs and plots.

Two runs:
  fall  the plant alone with zero torques from the paper's zero-velocity stance
        (swing knee flexed, the paper's K0 = -10, KM = 30): it collapses and the
        failure is reported;
  walk  the plant driven by the paper's PD controller (eq 15), written here in
        Python and stepped with fmpy's FMU2Slave at a fixed communication
        step, from the reference gait of docs/model.md (K0 = -35, KM = 50,
        torso set point 1.75 rad): it walks down the 3 degree slope.
"""
import argparse
import math
import pathlib
import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime  # noqa: E402

COLUMNS = (
    [f"q[{i}]" for i in range(1, 7)]
    + [f"qd[{i}]" for i in range(1, 7)]
    + ["phase", "step", "fallen", "failure", "E", "fri", "grf_t", "grf_n", "hip_y", "hip_z", "com_y", "com_z", "t_event"]
    + ["t_collision", "step_length"] + [f"qc[{i}]" for i in range(1, 7)] + [f"qdc[{i}]" for i in range(1, 7)]
)

# Fixed point of the reference gait just after a ground collision (docs/model.md).
GAIT_X0 = [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437,
           0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675]
GAIT_PARAMS = {"K0": -35.0, "KM": 50.0}


def pd_torques(q, qd, torso=1.75, kp4=150.0, kd4=100.0, kp6=80.0, kd6=10.0):
    """Eq 15: PD on the absolute torso angle (through tau[3]) and the swing-foot angle (tau[6])."""
    th3, th3d = q[0] + q[1] + q[2], qd[0] + qd[1] + qd[2]
    th6 = q[0] + q[1] + q[3] + q[4] + q[5]
    th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5]
    return [0.0, 0.0, kp4 * (torso - th3) - kd4 * th3d, 0.0, 0.0, kp6 * (0.0 - th6) - kd6 * th6d]


def walk(fmu_path, stop, h, tmp):
    """Closed loop: fmpy steps the plant FMU, the PD law runs in Python between steps."""
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = {v.name: v for v in md.modelVariables}
    unzipdir = extract(str(fmu_path), unzipdir=str(pathlib.Path(tmp).resolve()))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    for i in range(6):
        fmu.setReal([vr[f"q0[{i + 1}]"], vr[f"qd0[{i + 1}]"]], [GAIT_X0[i], GAIT_X0[6 + i]])
    fmu.setReal([vr[k] for k in GAIT_PARAMS], list(GAIT_PARAMS.values()))
    fmu.exitInitializationMode()
    q_vr = [vr[f"q[{i}]"] for i in range(1, 7)]
    qd_vr = [vr[f"qd[{i}]"] for i in range(1, 7)]
    tau_vr = [vr[f"tau[{i}]"] for i in range(1, 7)]

    def sample(t):
        row = [t]
        for c in COLUMNS:
            v = names[c]
            if v.type == "Real":
                row.append(fmu.getReal([vr[c]])[0])
            elif v.type == "Integer":
                row.append(fmu.getInteger([vr[c]])[0])
            else:
                row.append(float(fmu.getBoolean([vr[c]])[0]))
        return row

    rows, t = [sample(0.0)], 0.0
    n = int(round(stop / h))
    for k in range(n):
        fmu.setReal(tau_vr, pd_torques(fmu.getReal(q_vr), fmu.getReal(qd_vr)))
        try:
            fmu.doStep(t, h)
        except FMICallException:
            t = fmu.getRealStatus(fmi2LastSuccessfulTime)
            rows.append(sample(t))
            break
        t = (k + 1) * h
        rows.append(sample(t))
    fmu.terminate()
    fmu.freeInstance()
    shutil.rmtree(unzipdir, ignore_errors=True)
    dtype = [("time", float)] + [(c, float) for c in COLUMNS]
    return np.array([tuple(r) for r in rows], dtype=dtype)


# The paper's zero-velocity stance (q2 = -1.3) with the swing knee flexed by 0.3 rad and the swing
# foot parallel to the ground, 5 cm up, and the paper's spring values.
FALL_START = {**{f"q0[{i + 1}]": q for i, q in enumerate([math.pi, -1.3, -0.6, -3.68, -0.3, 2.14])},
              **{f"qd0[{i}]": 0.0 for i in range(1, 7)}, "K0": -10.0, "KM": 30.0}


def fall(fmu_path, stop, h):
    return simulate_fmu(str(fmu_path), stop_time=stop, output_interval=h, output=list(COLUMNS),
                        start_values=FALL_START)


def write_csv(path, res):
    names = res.dtype.names
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for r in res:
            f.write(",".join(repr(float(r[n])) for n in names) + "\n")


def plot(path, res, title):
    t = res["time"]
    fig, ax = plt.subplots(5, 1, figsize=(9, 13), sharex=True)
    for i in range(1, 7):
        ax[0].plot(t, res[f"q[{i}]"], label=f"q{i}")
        ax[1].plot(t, res[f"qd[{i}]"], label=f"qd{i}")
    ax[0].set_ylabel("q (rad)")
    ax[1].set_ylabel("qd (rad/s)")
    ax[2].plot(t, res["E"], "k", label="E (J)")
    ax[2].set_ylabel("energy (J)")
    ax[3].plot(t, res["grf_n"], label="normal")
    ax[3].plot(t, res["grf_t"], label="tangential")
    ax[3].set_ylabel("ground reaction (N)")
    ax[4].plot(t, res["hip_z"], label="hip height (m)")
    ax[4].step(t, res["phase"] / 10, where="post", label="phase / 10")
    ax[4].set_xlabel("t (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize=8, ncol=6)
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_phase_planes(path, res):
    fig, ax = plt.subplots(2, 3, figsize=(11, 6.5))
    for i in range(6):
        a = ax.flat[i]
        a.plot(res[f"q[{i + 1}]"], res[f"qd[{i + 1}]"], lw=0.8)
        a.set_xlabel(f"q{i + 1} (rad)")
        a.set_ylabel(f"qd{i + 1} (rad/s)")
        a.grid(True, alpha=0.3)
    fig.suptitle("phase planes (Fig 5)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def summary(name, res, energy=False):
    t = res["time"]
    steps = int(res["step"][-1])
    fallen = bool(res["fallen"][-1])
    e = res["E"]
    first_event = int(np.argmax(res["t_event"] > 0)) if np.any(res["t_event"] > 0) else len(t)
    drift = float(np.max(np.abs(e[:first_event] - e[0])) / abs(e[0])) if first_event > 1 else 0.0
    print(f"{name}: t_end = {t[-1]:.6f} s, steps = {steps}, fallen = {fallen}, failure = {int(res['failure'][-1])}, "
          f"distance = {res['hip_y'][-1] - res['hip_y'][0]:.3f} m"
          + (f", relative energy drift before the first event = {drift:.1e}" if energy else ""))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fmu", default="target/fmu/biped_plant.fmu")
    ap.add_argument("--out", default="out")
    ap.add_argument("--stop", type=float, default=10.0, help="walk duration (s)")
    ap.add_argument("--step", type=float, default=1e-3, help="communication step (s)")
    args = ap.parse_args()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    res = fall(args.fmu, 2.0, args.step)
    write_csv(out / "plant_fall.csv", res)
    plot(out / "plant_fall.png", res, f"plant alone, zero torques: failure {int(res['failure'][-1])} at t = {res['time'][-1]:.4f} s")
    summary("fall", res, energy=True)

    res = walk(args.fmu, args.stop, args.step, out / "tmp_fmu")
    write_csv(out / "plant_walk_pd.csv", res)
    plot(out / "plant_walk_pd.png", res,
         f"plant + Python PD (eq 15) at 1 ms: {int(res['step'][-1])} steps in {res['time'][-1]:.2f} s")
    plot_phase_planes(out / "plant_walk_pd_phase.png", res)
    summary("walk", res)
    print(f"wrote {out}/plant_fall.csv, plant_fall.png, plant_walk_pd.csv, plant_walk_pd.png, plant_walk_pd_phase.png")


if __name__ == "__main__":
    main()
