"""The plant FMU driven by fmpy: validation, a free fall, start values, FMU state, bad starts."""
import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Terminated, fmi2LastSuccessfulTime
from fmpy.validation import validate_fmu

# The paper's zero-velocity stance (q2 = -1.3) with the swing knee flexed by
# 0.3 rad and the swing foot kept parallel to the ground, so it starts in the air.
Q0 = [math.pi, -1.3, -0.6, -3.68, -0.3, 2.14]


def test_validate_fmu_reports_no_problems(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_model_description_names_and_units(plant_fmu):
    from fmpy import read_model_description

    md = read_model_description(str(plant_fmu))
    names = {v.name: v for v in md.modelVariables}
    for i in range(1, 7):
        assert names[f"q[{i}]"].causality == "output" and names[f"q[{i}]"].unit == "rad"
        assert names[f"qd[{i}]"].unit == "rad/s"
        assert names[f"tau[{i}]"].causality == "input" and names[f"tau[{i}]"].unit == "N.m"
        assert names[f"d[{i}]"].causality == "input"
        assert names[f"m[{i}]"].causality == "parameter"
    assert "no effect" in names["tau[1]"].description
    assert names["phase"].type == "Integer" and names["fallen"].type == "Boolean"
    assert all(v.description for v in md.modelVariables)
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


def _fall(plant_fmu, **start):
    values = {f"q0[{i + 1}]": q for i, q in enumerate(Q0)}
    values.update({f"qd0[{i}]": 0.0 for i in range(1, 7)})
    values.update({"K0": -10.0, "KM": 30.0})  # the paper's spring
    values.update(start)
    out = [f"q[{i}]" for i in range(1, 7)] + ["E", "phase", "step", "fallen", "failure", "t_event", "hip_z"]
    return simulate_fmu(str(plant_fmu), stop_time=5.0, output_interval=1e-3, start_values=values, output=out)


def test_zero_torques_from_zero_velocity_stance_falls_and_is_reported(plant_fmu):
    res = _fall(plant_fmu)
    t = res["time"]
    assert res["fallen"][-1], "a robot without torques must fall"
    assert res["failure"][-1] != 0
    assert t[-1] < 5.0, "the run must end at the fall, not at the stop time"
    assert not res["fallen"][0]
    assert set(np.unique(res["phase"])) <= {1, 2, 3}
    assert res["step"][-1] >= 0
    # Energy is conserved until the first event (a phase change or an impact):
    # in every continuous phase there are no torques and the spring is conservative.
    before = res["t_event"] == 0.0
    e = res["E"][before]
    assert len(e) > 10
    assert np.max(np.abs(e - e[0])) <= 1e-7 * abs(e[0])
    # and never grows through the run: impacts only dissipate
    assert np.max(res["E"]) <= res["E"][0] * (1 + 1e-7)


def test_start_values_reach_the_model(plant_fmu):
    q0 = list(Q0)
    q0[3] = -3.6
    res = _fall(plant_fmu, **{"q0[4]": q0[3], "phi": 0.0})
    assert res["q[4]"][0] == pytest.approx(-3.6, abs=1e-15)
    res0 = _fall(plant_fmu)
    assert res["E"][0] != res0["E"][0], "phi changes the potential energy at the same pose"


def _run(slave, t0, t1, h):
    rows = []
    t = t0
    n = int(round((t1 - t0) / h))
    for _ in range(n):
        slave.fmu.doStep(t, h)
        t += h
        rows.append(slave.reals("q") + slave.reals("qd"))
    return np.array(rows), t


def test_save_restore_and_serialize_continue_bit_identically(plant_fmu, slave_factory):
    a = slave_factory(plant_fmu)
    a.initialise()
    _, t = _run(a, 0.0, 0.08, 1e-3)
    state = a.fmu.getFMUstate()
    blob = a.fmu.serializeFMUstate(state)
    ref, _ = _run(a, t, t + 0.08, 1e-3)
    a.fmu.setFMUstate(state)
    again, _ = _run(a, t, t + 0.08, 1e-3)
    assert np.array_equal(ref, again)
    a.fmu.freeFMUstate(state)

    b = slave_factory(plant_fmu)
    b.initialise()
    st = b.fmu.deSerializeFMUstate(blob)
    b.fmu.setFMUstate(st)
    b.fmu.freeFMUstate(st)
    other, _ = _run(b, t, t + 0.08, 1e-3)
    assert np.array_equal(ref, other)


def test_nan_input_is_refused_and_leaves_the_state(plant_fmu, slave_factory):
    s = slave_factory(plant_fmu)
    s.initialise()
    s.fmu.doStep(0.0, 1e-3)
    before = s.reals("q")
    with pytest.raises(FMICallException):
        s.set(**{"tau[3]": float("nan")})
    assert s.real("tau[3]") == [0.0]
    with pytest.raises(FMICallException):
        s.set(**{"d[2]": float("inf")})
    assert "tau[3]" in s.text() or "NaN" in s.text() or "finite" in s.text()
    assert s.reals("q") == before
    s.fmu.doStep(1e-3, 1e-3)


@pytest.mark.parametrize("name,value", [("m[2]", -1.0), ("l[4]", 0.0), ("tol", 0.0), ("mu", -0.5), ("q0[1]", 3.3)])
def test_non_physical_parameters_are_refused_at_initialisation(plant_fmu, slave_factory, name, value):
    s = slave_factory(plant_fmu)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.set(**{name: value})
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert name in s.text(), s.text()


@pytest.mark.parametrize("values,words", [
    # the section 4.2 pose as printed: the other heel 0.68 mm below the ground
    ({"q0[4]": -3.68}, ["other (swing) foot's heel", "6.777", "m below the ground"]),
    # a contact set the state does not satisfy: the walking gait's swing foot is in the air
    ({"contact0[1]": 2, "contact0[2]": 3}, ["contact0[2]", "other heel is in the contact set", "m above the ground"]),
])
def test_a_foot_below_the_ground_or_a_wrong_contact_set_is_refused(plant_fmu, slave_factory, values, words):
    s = slave_factory(plant_fmu)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    if "q0[4]" in values:
        pose = [math.pi, -1.3, -0.6, -3.68, 0.0, math.pi - 1.3]
        s.set(**{f"q0[{i}]": pose[i - 1] for i in range(1, 7)}, **{f"qd0[{i}]": 0.0 for i in range(1, 7)})
    else:
        s.fmu.setInteger([s.vr[n] for n in values], list(values.values()))
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    for w in words:
        assert w in s.text(), s.text()


def test_fall_ends_with_discard_and_terminated_status(plant_fmu, slave_factory):
    s = slave_factory(plant_fmu)
    s.initialise()
    t, h = 0.0, 1e-2
    with pytest.raises(FMICallException) as exc:
        for _ in range(1000):
            s.fmu.doStep(t, h)
            t += h
    assert exc.value.status == 2  # fmi2Discard
    assert s.fmu.getBooleanStatus(fmi2Terminated)
    t_last = s.fmu.getRealStatus(fmi2LastSuccessfulTime)
    assert t <= t_last < t + h
    assert s.fmu.getBoolean([s.vr["fallen"]]) == [True]
