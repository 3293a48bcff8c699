"""The controller FMU biped_controller driven by fmpy: validation, a run on its own, eq 15 and the
gravity compensation (eq 16-18) against an independent Python transcription, and a short
Gauss-Seidel walk with the plant FMU."""
import math

import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

# The notes' fixed point of the reference gait (just after a ground collision).
FIXED_POINT = [3.138164, -1.436360, 0.106832, -3.669784, 0, 1.376437,
               0, -0.955289, 0.998408, 0.127856, 0, -0.707675]
Q, QD = FIXED_POINT[:6], FIXED_POINT[6:]
DEG3 = math.radians(3.0)
# Table 1 and the controller's defaults
M = [0.5, 10.0, 20.0, 6.8, 3.2, 0.5]
L = [0.1, 0.8, 0.625, 0.4, 0.4, 0.1]
C = [0.05, 0.28, 0.2, 0.163, 0.128, 0.05]
G0 = 9.81


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def eq15(q, qd, kp4=150.0, kd4=100.0, kp6=80.0, kd6=10.0, th4d=1.75, th6d=0.0):
    th3, th3d = q[0] + q[1] + q[2], qd[0] + qd[1] + qd[2]
    th6, th6d_ = q[0] + q[1] + q[3] + q[4] + q[5], qd[0] + qd[1] + qd[3] + qd[4] + qd[5]
    return [0.0, 0.0, kp4 * wrap(th4d - th3) - kd4 * th3d, 0.0, 0.0, kp6 * wrap(th6d - th6) - kd6 * th6d_]


def gravity(q, phi):
    """g(q) = dV/dq, V = sum_j b_j g0 sin(th_j - phi), written out independently of the Rust code."""
    th2 = q[0] + q[1]
    th = [q[0], th2, th2 + q[2], th2 + q[3], th2 + q[3] + q[4], th2 + q[3] + q[4] + q[5]]
    # COM of body k = sum_j a[k][j] e(th_j)
    a = [[C[0], 0, 0, 0, 0, 0],
         [L[0], L[1] - C[1], 0, 0, 0, 0],
         [L[0], L[1], C[2], 0, 0, 0],
         [L[0], L[1], 0, C[3], 0, 0],
         [L[0], L[1], 0, L[3], C[4], 0],
         [L[0], L[1], 0, L[3], L[4], C[5]]]
    b = [sum(M[k] * a[k][j] for k in range(6)) for j in range(6)]
    ga = [b[j] * G0 * math.cos(th[j] - phi) for j in range(6)]
    # which absolute angles each q_i enters (th = S q), so g = S^T ga
    enters = [range(6), range(1, 6), [2], [3, 4, 5], [4, 5], [5]]
    return [sum(ga[j] for j in js) for js in enters]


def test_validate_fmu_reports_no_problems(controller_fmu):
    assert validate_fmu(str(controller_fmu)) == []


def test_model_description(controller_fmu):
    md = read_model_description(str(controller_fmu))
    v = {x.name: x for x in md.modelVariables}
    for i in range(1, 7):
        assert v[f"q[{i}]"].causality == "input" and v[f"q[{i}]"].unit == "rad"
        assert v[f"qd[{i}]"].causality == "input" and v[f"qd[{i}]"].unit == "rad/s"
        assert v[f"tau[{i}]"].causality == "output" and v[f"tau[{i}]"].unit == "N.m"
        assert v[f"tau_gc[{i}]"].causality == "output"
        for p in "mlcI":
            assert v[f"{p}[{i}]"].causality == "parameter"
    assert "always 0" in v["tau[1]"].description
    assert v["phase"].type == "Integer" and v["phase"].causality == "input"
    assert v["step"].type == "Integer" and v["mode"].type == "Integer"
    assert v["gravity_compensation"].type == "Boolean"
    for n in ["Kp4", "Kd4", "Kp6", "Kd6", "theta4d", "theta6d", "phi", "phi0", "g0"]:
        assert v[n].causality == "parameter" and v[n].unit
    assert all(x.description for x in md.modelVariables)


def test_simulate_alone_at_start_values(controller_fmu):
    res = simulate_fmu(str(controller_fmu), stop_time=0.1, output_interval=1e-2,
                       output=["tau[1]", "tau[3]", "tau[6]", "mode", "e_torso"])
    assert len(res) >= 10
    # inputs at 0: th3 = 0, so tau3 = Kp4 * 1.75
    assert np.allclose(res["tau[3]"], 150 * 1.75)
    assert np.all(res["tau[1]"] == 0) and np.all(res["tau[6]"] == 0)
    assert np.all(res["mode"] == 1)
    assert np.allclose(res["e_torso"], 1.75)


def _ready(slave_factory, path, reals=None, integers=None, booleans=None):
    s = slave_factory(path)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    for name, x in (reals or {}).items():
        s.fmu.setReal([s.vr[name]], [x])
    for name, x in (integers or {}).items():
        s.fmu.setInteger([s.vr[name]], [x])
    for name, x in (booleans or {}).items():
        s.fmu.setBoolean([s.vr[name]], [x])
    s.fmu.exitInitializationMode()
    return s


def _set_state(s, q, qd, phase):
    s.fmu.setReal([s.vr[f"q[{i}]"] for i in range(1, 7)], list(q))
    s.fmu.setReal([s.vr[f"qd[{i}]"] for i in range(1, 7)], list(qd))
    s.fmu.setInteger([s.vr["phase"]], [phase])


def test_torques_are_eq15_for_the_current_inputs(controller_fmu, slave_factory):
    gains = {"Kp4": 120.0, "Kd4": 90.0, "Kp6": 70.0, "Kd6": 12.0, "theta4d": 1.7, "theta6d": 0.05}
    s = _ready(slave_factory, controller_fmu, reals=gains)
    rng = np.random.default_rng(1)
    t = 0.0
    for k in range(5):
        q = np.array(Q) + rng.normal(0, 0.2, 6)
        qd = np.array(QD) + rng.normal(0, 0.5, 6)
        _set_state(s, q, qd, 2)
        # read right after setting (direct feedthrough), no step in between
        tau = s.reals("tau")
        want = eq15(q, qd, 120.0, 90.0, 70.0, 12.0, 1.7, 0.05)
        assert np.allclose(tau, want, rtol=0, atol=1e-10), (tau, want)
        assert abs(s.real("theta_torso")[0] - wrap(q[0] + q[1] + q[2])) < 1e-12
        assert abs(s.real("e_torso")[0] - wrap(1.7 - (q[0] + q[1] + q[2]))) < 1e-12
        h = [1e-3, 0.5, 1e-7, 2.0, 1e-3][k]  # any h > 0 is fine for a static law
        s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        assert np.allclose(s.reals("tau"), want, rtol=0, atol=1e-10)


def test_gravity_compensation_zero_on_design_slope_and_eq18_otherwise(controller_fmu, slave_factory):
    same = _ready(slave_factory, controller_fmu)
    _set_state(same, Q, QD, 2)
    assert same.reals("tau_gc") == [0.0] * 6
    assert np.allclose(same.reals("tau"), eq15(Q, QD), atol=1e-10)

    phi, phi0 = 0.0, DEG3
    other = _ready(slave_factory, controller_fmu, reals={"phi": phi, "phi0": phi0})
    diff = np.array(gravity(Q, phi)) - np.array(gravity(Q, phi0))
    # 4 (double support, the other knee locked) is read as 3, 5 (the other knee free) as 2
    for phase, compensated in [(1, [1, 2, 3, 4, 5]), (2, [1, 2, 3, 4, 5]), (3, [1, 2, 3, 5]),
                               (4, [1, 2, 3, 5]), (5, [1, 2, 3, 4, 5])]:
        _set_state(other, Q, QD, phase)
        gc = np.array(other.reals("tau_gc"))
        want = np.zeros(6)
        want[compensated] = diff[compensated]
        assert np.allclose(gc, want, rtol=1e-12, atol=1e-10), (phase, gc, want)
        assert gc[0] == 0.0 and np.max(np.abs(gc)) > 1.0
        assert np.allclose(other.reals("tau"), np.array(eq15(Q, QD)) + gc, atol=1e-10)
    assert abs(diff[0]) > 0.1  # the toe term the compensation cannot apply

    off = _ready(slave_factory, controller_fmu, reals={"phi": phi, "phi0": phi0},
                 booleans={"gravity_compensation": False})
    _set_state(off, Q, QD, 2)
    assert off.reals("tau_gc") == [0.0] * 6


def test_phase_accepts_the_plants_codes_1_to_5_and_refuses_others(controller_fmu, slave_factory):
    s = _ready(slave_factory, controller_fmu)
    for phase in [1, 2, 3, 4, 5]:
        s.fmu.setInteger([s.vr["phase"]], [phase])
        assert s.fmu.getInteger([s.vr["phase"]]) == [phase]
    for bad in [0, 6]:
        try:
            s.fmu.setInteger([s.vr["phase"]], [bad])
            raise AssertionError(f"phase = {bad} was accepted")
        except Exception as e:  # fmpy raises FMICallException on fmi2Error
            assert "FMI" in type(e).__name__ or "setInteger" in str(e), e
        assert "phase must be 1 to 5" in s.text()
        assert s.fmu.getInteger([s.vr["phase"]]) == [5]


def test_invalid_parameter_is_refused_naming_it(controller_fmu, slave_factory):
    s = slave_factory(controller_fmu)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    s.fmu.setReal([s.vr["phi0"]], [1.0])
    try:
        s.fmu.exitInitializationMode()
        raise AssertionError("phi0 = 1 rad was accepted")
    except Exception as e:  # fmpy raises FMICallException on fmi2Error
        assert "exitInitializationMode" in str(e) or "FMI" in type(e).__name__
    assert "phi0" in s.text()


def test_gauss_seidel_walk_with_the_plant(plant_fmu, controller_fmu, slave_factory):
    """Read q, qd, phase from the plant, set them on the controller, read tau, step both: the
    reference gait keeps walking (2 steps, about 2.3 s at h = 1 ms)."""
    start = {f"q0[{i + 1}]": x for i, x in enumerate(Q)}
    start.update({f"qd0[{i + 1}]": x for i, x in enumerate(QD)})
    start.update({"K0": -35.0, "KM": 50.0})
    plant = _ready(slave_factory, plant_fmu, reals=start)
    ctrl = _ready(slave_factory, controller_fmu)
    pq = [plant.vr[f"q[{i}]"] for i in range(1, 7)] + [plant.vr[f"qd[{i}]"] for i in range(1, 7)]
    cq = [ctrl.vr[f"q[{i}]"] for i in range(1, 7)] + [ctrl.vr[f"qd[{i}]"] for i in range(1, 7)]
    ctau = [ctrl.vr[f"tau[{i}]"] for i in range(1, 7)]
    ptau = [plant.vr[f"tau[{i}]"] for i in range(1, 7)]
    h, t = 1e-3, 0.0
    step = 0
    while step < 2:
        ctrl.fmu.setReal(cq, plant.fmu.getReal(pq))
        ctrl.fmu.setInteger([ctrl.vr["phase"], ctrl.vr["step"]], plant.fmu.getInteger([plant.vr["phase"], plant.vr["step"]]))
        plant.fmu.setReal(ptau, ctrl.fmu.getReal(ctau))
        plant.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        ctrl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        step = plant.fmu.getInteger([plant.vr["step"]])[0]
        assert t < 2.5, f"only {step} steps by t = {t}"
    assert abs(t - 2 * 1.119) < 0.05
    assert not plant.fmu.getBoolean([plant.vr["fallen"]])[0]


def test_hybrid_law_reads_its_resources_through_fmpy(controller_fmu, slave_factory):
    """law = 2 needs resources/hinf_gains.json and resources/limit_cycle.json, which fmpy passes
    as fmuResourceLocation: PD on the cycle, H-infinity (mode 2) once the robot is farther than C
    from it, committed by doStep."""
    s = _ready(slave_factory, controller_fmu, integers={"law": 2})
    _set_state(s, Q, QD, 2)
    assert s.fmu.getInteger([s.vr["mode"]]) == [1]
    assert s.real("distance")[0] < 0.15
    assert np.allclose(s.reals("tau"), eq15(Q, QD), rtol=0, atol=1e-9)
    far = list(Q)
    far[2] += 0.3
    _set_state(s, far, QD, 2)
    assert s.fmu.getInteger([s.vr["mode"]]) == [2]
    assert s.real("distance")[0] > 0.15
    assert s.fmu.getInteger([s.vr["hinf_phases"]]) == [0]
    s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert s.fmu.getInteger([s.vr["hinf_phases"]]) == [1]
    assert "H-infinity" in s.text()
