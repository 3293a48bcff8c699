"""Standing with the hold law: the plant and the controller (law = 3) stepped by fmpy's FMU2Slave
from section 4.2's zero-velocity pose, both feet flat on the ground, for 10 s.

The hold law keeps every actuated joint at the pose it latched at the first step and adds that pose's
static torques (both centres of pressure at mid-sole), so nothing should happen: no event, the plant's
step stays 0, its phase stays 4 (double support, the other knee locked), both feet flat
(contact[1] = contact[2] = 3), and the normal forces carry the weight, fn[1] + fn[2] = m g cos(phi).
This needs the plant's double support (the multi-contact automaton of issue 13): today's plant has
the other foot in the air and ends the run with a scuff at t = 0.
"""
import math

import numpy as np

from conftest import fmu_path

STOP, H = 10.0, 1e-3
# the walking preset that `biped simulate` sets on the plant (plant::Params::walking_preset())
PRESET = {"K0": -35.0, "KM": 50.0}
# section 4.2's start (analysis::experiment::ZERO_VELOCITY_X0): both feet flat, zero rates
POSE = [math.pi, -1.3, -0.6, -2.0 * (math.pi - 1.3), 0.0, math.pi - 1.3]


def names6(prefix):
    return [f"{prefix}[{i}]" for i in range(1, 7)]


def start(slave, name):
    return float(slave.var[name].start)


def test_hold_law_stands_ten_seconds_on_both_flat_feet(slave_factory):
    plant = slave_factory(fmu_path("biped_plant"))
    ctrl = slave_factory(fmu_path("biped_controller"))
    plant.initialise(**PRESET,
                     **{f"q0[{i}]": POSE[i - 1] for i in range(1, 7)},
                     **{f"qd0[{i}]": 0.0 for i in range(1, 7)})
    ctrl.fmu.setupExperiment(startTime=0.0)
    ctrl.fmu.enterInitializationMode()
    ctrl.fmu.setInteger([ctrl.vr["law"]], [3])
    ctrl.fmu.exitInitializationMode()

    weight = sum(start(plant, f"m[{i}]") for i in range(1, 7)) * start(plant, "g0")
    normal = weight * math.cos(start(plant, "phi"))

    vrs = lambda s, ns: [s.vr[n] for n in ns]  # noqa: E731
    p_out, c_in = vrs(plant, names6("q") + names6("qd")), vrs(ctrl, names6("q") + names6("qd"))
    p_int, c_int = vrs(plant, ["phase", "step"]), vrs(ctrl, ["phase", "step"])
    c_tau, p_tau = vrs(ctrl, names6("tau")), vrs(plant, names6("tau"))
    p_contact = vrs(plant, ["contact[1]", "contact[2]"])
    p_fn = vrs(plant, ["fn[1]", "fn[2]"])
    n = int(round(STOP / H))
    t = 0.0
    worst = 0.0
    for k in range(n + 1):
        # the forces hold the weight for the torques acting: pass the controller's torques first
        x = plant.fmu.getReal(p_out)
        phase, step = plant.fmu.getInteger(p_int)
        ctrl.fmu.setReal(c_in, x)
        ctrl.fmu.setInteger(c_int, [phase, step])
        plant.fmu.setReal(p_tau, ctrl.fmu.getReal(c_tau))
        contact = plant.fmu.getInteger(p_contact)
        fn = plant.fmu.getReal(p_fn)
        assert step == 0, f"t = {t}: step {step}"
        assert phase == 4, f"t = {t}: phase {phase}, not double support with the other knee locked"
        assert contact == [3, 3], f"t = {t}: contact {contact}, not both feet flat"
        err = abs(fn[0] + fn[1] - normal) / normal
        worst = max(worst, err)
        assert err <= 1e-6, f"t = {t}: fn[1] + fn[2] = {fn[0] + fn[1]} N, m g cos(phi) = {normal} N"
        if k == n:
            break
        plant.fmu.doStep(t, H)
        ctrl.fmu.doStep(t, H)
        t = (k + 1) * H
    assert plant.fmu.getBoolean([plant.vr["fallen"]]) == [False]
    assert ctrl.fmu.getInteger([ctrl.vr["mode"]]) == [3]
    assert np.allclose(plant.fmu.getReal(p_out)[:6], POSE, rtol=0, atol=1e-6)
    print(f"stood {STOP} s: largest relative error of fn[1] + fn[2] against m g cos(phi): {worst:.2e}")
