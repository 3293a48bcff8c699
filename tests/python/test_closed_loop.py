"""The closed loop stepped by fmpy's FMU2Slave reproduces the Rust master's trajectory.

Both masters use the same Gauss-Seidel order at a fixed communication step:
plant outputs (q, qd, phase, step) -> controller inputs; controller outputs
(tau, direct feedthrough) -> plant inputs; fmi2DoStep(plant); fmi2DoStep(controller).
"""
import csv
import subprocess

import numpy as np
import pytest

from conftest import fmu_path, run_biped

STOP, H = 3.0, 1e-3
# the walking preset that `biped simulate --gait lean-back` sets on the plant (plant::Params::walking_preset())
PRESET = {"K0": -35.0, "KM": 50.0}


@pytest.fixture(scope="module")
def master_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("master") / "run.csv"
    run_biped("simulate", "--gait", "lean-back", "--plant", str(fmu_path("biped_plant")),
              "--controller", str(fmu_path("biped_controller")), "--stop", str(STOP), "--step", str(H),
              "--out", str(out), stdout=subprocess.DEVNULL)
    with open(out) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array([[float(v) for v in r] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(header)}


def names6(prefix):
    return [f"{prefix}[{i}]" for i in range(1, 7)]


def gauss_seidel(plant, ctrl, stop, h):
    """Steps the initialised plant and controller slaves; returns [q, qd] at every communication point."""
    vrs = lambda s, ns: [s.vr[n] for n in ns]  # noqa: E731
    p_out, c_in = vrs(plant, names6("q") + names6("qd")), vrs(ctrl, names6("q") + names6("qd"))
    p_int, c_int = vrs(plant, ["phase", "step"]), vrs(ctrl, ["phase", "step"])
    c_tau, p_tau = vrs(ctrl, names6("tau")), vrs(plant, names6("tau"))
    n = int(round(stop / h))
    traj = np.empty((n + 1, 12))
    t = 0.0
    for k in range(n + 1):
        x = plant.fmu.getReal(p_out)
        traj[k] = x
        if k == n:
            break
        ctrl.fmu.setReal(c_in, x)
        ctrl.fmu.setInteger(c_int, plant.fmu.getInteger(p_int))
        plant.fmu.setReal(p_tau, ctrl.fmu.getReal(c_tau))
        plant.fmu.doStep(t, h)
        ctrl.fmu.doStep(t, h)
        t = (k + 1) * h
    return traj


def test_fmpy_gauss_seidel_loop_matches_the_rust_master(master_run, slave_factory):
    ref = master_run
    plant = slave_factory(fmu_path("biped_plant"))
    ctrl = slave_factory(fmu_path("biped_controller"))
    plant.initialise(**PRESET,
               **{f"q0[{i}]": ref[f"q[{i}]"][0] for i in range(1, 7)},
               **{f"qd0[{i}]": ref[f"qd[{i}]"][0] for i in range(1, 7)})
    ctrl.initialise()
    traj = gauss_seidel(plant, ctrl, STOP, H)
    n = int(round(STOP / H))
    assert len(ref["time"]) == n + 1
    assert np.allclose(ref["time"], np.arange(n + 1) * H, rtol=0, atol=1e-12)
    master = np.column_stack([ref[c] for c in names6("q") + names6("qd")])
    assert plant.fmu.getInteger([plant.vr["step"]])[0] >= 2, "the loop must walk through collisions"
    err = np.max(np.abs(master - traj))
    print(f"max deviation between the fmpy loop and the Rust master: {err:.3e}")
    assert err <= 1e-9, f"max deviation {err}"


def test_the_two_fmus_walk_with_their_default_values(slave_factory):
    plant = slave_factory(fmu_path("biped_plant"))
    ctrl = slave_factory(fmu_path("biped_controller"))
    plant.initialise()
    ctrl.initialise()
    gauss_seidel(plant, ctrl, 3.5, H)
    assert plant.fmu.getInteger([plant.vr["step"]])[0] == 3
    assert plant.fmu.getBoolean([plant.vr["fallen"]]) == [False]
