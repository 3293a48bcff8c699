"""The plant FMU as FMI 2.0 Model Exchange under real ME masters.

* fmpy's `simulate_fmu(..., fmi_type='ModelExchange')` with CVode on the plant alone (zero torques)
  follows the co-simulation trajectory and meets its events at the same times, to the solvers'
  tolerances;
* a Python master of our own (fmpy's low-level `FMU2Model` and its `CVodeSolver`, with a simple
  event loop) integrates the ME plant with the repository's controller FMU (co-simulation, its
  default law 1: PD plus gravity compensation) as the controller, exchanging values every 1 ms
  (zero-order hold, the Gauss-Seidel order of `biped simulate`): it walks, step for step as the
  co-simulation loop does.
"""
import math
import shutil
from ctypes import byref

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, \
    fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, calloc, free
from fmpy.logging import addLoggerProxy
from fmpy.sundials import CVodeSolver
from fmpy.validation import validate_fmu

from conftest import _LOGGERS_KEPT_ALIVE, fmu_path

STATES = [f"q[{i}]" for i in range(1, 7)] + [f"qd[{i}]" for i in range(1, 7)]
# the paper's zero-velocity stance with the swing knee flexed by 0.3 rad (test_plant_fmu.py), the
# paper's spring: the foot turns flat -> toe, then the swing foot scuffs
STANCE = {**{f"q0[{i + 1}]": q for i, q in enumerate([math.pi, -1.3, -0.6, -3.68, -0.3, 2.14])},
          **{f"qd0[{i}]": 0.0 for i in range(1, 7)}, "K0": -10.0, "KM": 30.0}


def test_model_description_declares_model_exchange(plant_fmu):
    md = read_model_description(str(plant_fmu))
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "biped_plant"
    assert md.numberOfContinuousStates == 12
    assert md.numberOfEventIndicators == 14, "one per guard of plant::hybrid::GUARDS"
    ders = [u.variable for u in md.derivatives]
    assert [d.name for d in ders] == [f"qd[{i}]" for i in range(1, 7)] + [f"qdd[{i}]" for i in range(1, 7)]
    assert [d.derivative.name for d in ders] == STATES
    # der(q[i]) = qd[i] depends on qd[i] alone; qdd on the states and the acting torques (not tau[1])
    index = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.derivatives[0].dependencies] == ["qd[1]"]
    deps = {v.name for v in md.derivatives[6].dependencies}
    assert deps == set(STATES) | {f"tau[{i}]" for i in range(2, 7)} | {f"d[{i}]" for i in range(1, 7)}
    assert index["qdd[1]"].causality == "local"
    assert validate_fmu(str(plant_fmu)) == []


def _events(result):
    """The distinct event times of the `t_event` output after the start."""
    return sorted({t for t in result["t_event"] if t > 0.0})


@pytest.mark.parametrize("start", [{}, STANCE], ids=["walking-fixed-point", "zero-velocity-stance"])
def test_cvode_follows_the_co_simulation_trajectory_and_events(plant_fmu, start):
    out = STATES + ["t_event", "phase"]
    cs = simulate_fmu(str(plant_fmu), stop_time=2.0, output_interval=1e-3, start_values=start, output=out)
    me = simulate_fmu(str(plant_fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                      stop_time=2.0, output_interval=1e-3, start_values=start, output=out, record_events=True)
    # both end where the robot falls (co-simulation: fmi2Discard at the failure; ME: terminateSimulation
    # in the event iteration at the located zero)
    t_fall = cs["time"][-1]
    assert t_fall < 2.0, "the plant without torques falls"
    assert abs(me["time"][-1] - t_fall) < 1e-7, (me["time"][-1], t_fall)
    # the events on the way (t_event records each; the fall is the end time)
    ev_cs, ev_me = _events(cs)[:-1], _events(me)
    assert len(ev_me) == len(ev_cs), (ev_me, ev_cs)
    assert np.allclose(ev_me, ev_cs, rtol=0, atol=1e-7), (ev_me, ev_cs)
    assert set(me["phase"]) == set(cs["phase"])
    # the trajectory on the co-simulation's grid
    keep = cs["time"] <= me["time"][-1]
    t = cs["time"][keep]
    _, first = np.unique(me["time"], return_index=True)  # the event instants are recorded twice
    for name in STATES:
        x_me = np.interp(t, me["time"][first], me[name][first])
        err = np.max(np.abs(x_me - cs[name][keep]))
        assert err < 1e-5, f"{name}: {err:.3e}"


class MeMaster:
    """The ME plant under our own master: CVode between communication points (inputs held), an event
    iteration at every communication point (the inputs changed, as at the start of each fmi2DoStep
    of co-simulation) and at every zero CVode locates."""

    def __init__(self, path, tmpdir, start, rtol=1e-10):
        self.md = read_model_description(str(path))
        self.unzipdir = extract(str(path), unzipdir=str(tmpdir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages = []
        self.state_events, self.jumps = 0, 0

        def logger(_env, _name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        cb = fmi2CallbackFunctions()
        c_logger = fmi2CallbackLoggerTYPE(logger)
        cb.logger = c_logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(cb))
        _LOGGERS_KEPT_ALIVE.append((cb, c_logger, self))  # see conftest.py
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName="plant_me")
        self.fmu.instantiate(callbacks=cb)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in start.items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.exitInitializationMode()
        self.t = 0.0
        self.terminated = not self.event_iteration()
        self.fmu.enterContinuousTimeMode()

        class NoInput:
            def apply(self, *args, **kwargs):
                pass

        self.solver = CVodeSolver(set_time=self.fmu.setTime, startTime=0.0, maxStep=1e-3, relativeTolerance=rtol,
                                  nx=self.md.numberOfContinuousStates, nz=self.md.numberOfEventIndicators,
                                  get_x=self.fmu.getContinuousStates, set_x=self.fmu.setContinuousStates,
                                  get_dx=self.fmu.getDerivatives, get_z=self.fmu.getEventIndicators,
                                  get_nominals=self.fmu.getNominalsOfContinuousStates, input=NoInput())

    def event_iteration(self):
        """fmi2NewDiscreteStates until done; False if the plant asks to terminate."""
        while True:
            needed, terminate, _, changed, _, _ = self.fmu.newDiscreteStates()
            self.jumps += bool(changed)
            if terminate:
                return False
            if not needed:
                return True

    def handle_event(self):
        self.fmu.enterEventMode()
        ok = self.event_iteration()
        self.fmu.enterContinuousTimeMode()
        self.solver.reset(self.t)
        self.terminated = not ok

    def step(self, h):
        """From t to t + h with the inputs set now (held)."""
        self.handle_event()
        t_end = self.t + h
        while not self.terminated and self.t < t_end and not math.isclose(self.t, t_end, rel_tol=0, abs_tol=1e-12):
            state_event, _, self.t = self.solver.step(self.t, t_end)
            self.fmu.setTime(self.t)
            step_event, terminate = self.fmu.completedIntegratorStep()
            if terminate:
                self.terminated = True
            elif state_event or step_event:
                self.state_events += 1
                self.handle_event()
        self.t = t_end if not self.terminated else self.t

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def _names(prefix):
    return [f"{prefix}[{i}]" for i in range(1, 7)]


def _closed_loop(plant_get_real, plant_get_int, plant_set_tau, plant_step, ctrl, stop, h):
    """The Gauss-Seidel loop of test_closed_loop.py with the plant behind callables; the times of the
    plant's steps (swaps of the legs) and the final step count."""
    c_in = [ctrl.vr[n] for n in STATES]
    c_int = [ctrl.vr[n] for n in ["phase", "step"]]
    c_tau = [ctrl.vr[n] for n in _names("tau")]
    n = int(round(stop / h))
    swaps, last = [], 0
    for k in range(n):
        x = plant_get_real(STATES)
        phase, step = plant_get_int(["phase", "step"])
        if step != last:
            swaps.append(k * h)
            last = step
        ctrl.fmu.setReal(c_in, x)
        ctrl.fmu.setInteger(c_int, [phase, step])
        plant_set_tau(ctrl.fmu.getReal(c_tau))
        if not plant_step(k * h, h):
            break
        ctrl.fmu.doStep(k * h, h)
    return swaps, plant_get_int(["step"])[0]


def test_me_plant_walks_with_the_controller_fmu_as_its_pd(plant_fmu, controller_fmu, slave_factory, tmp_path):
    stop, h = 7.0, 1e-3
    # co-simulation reference: the same loop with the plant as a slave
    cs_plant, cs_ctrl = slave_factory(plant_fmu), slave_factory(controller_fmu)
    cs_plant.initialise()
    cs_ctrl.initialise()
    vr = cs_plant.vr

    def cs_step(t, dt):
        cs_plant.fmu.doStep(t, dt)  # raises on an error status
        return True

    cs_swaps, cs_steps = _closed_loop(
        lambda ns: cs_plant.fmu.getReal([vr[n] for n in ns]), lambda ns: cs_plant.fmu.getInteger([vr[n] for n in ns]),
        lambda tau: cs_plant.fmu.setReal([vr[n] for n in _names("tau")], tau), cs_step, cs_ctrl, stop, h)
    assert cs_steps >= 5

    plant = MeMaster(plant_fmu, tmp_path / "me", {})
    ctrl = slave_factory(controller_fmu)
    ctrl.initialise()
    pv = plant.vr

    def me_step(t, dt):
        plant.step(dt)
        return not plant.terminated

    try:
        me_swaps, me_steps = _closed_loop(
            lambda ns: plant.fmu.getReal([pv[n] for n in ns]), lambda ns: plant.fmu.getInteger([pv[n] for n in ns]),
            lambda tau: plant.fmu.setReal([pv[n] for n in _names("tau")], tau), me_step, ctrl, stop, h)
        assert not plant.terminated, plant.messages[-3:]
        assert not plant.fmu.getBoolean([pv["fallen"]])[0]
        assert me_steps >= 5, f"{me_steps} steps in {stop} s"
        assert me_steps == cs_steps
        # each swap of the legs on the same communication point as in co-simulation (or the next)
        assert np.allclose(me_swaps, cs_swaps, rtol=0, atol=1.5 * h), (me_swaps, cs_swaps)
        assert plant.state_events >= 2 * me_steps, "CVode located the knee strikes and the ground collisions"
        # every impact (knee strike, ground collision with relabelling) is a jump of the states
        assert plant.jumps >= 2 * me_steps, plant.jumps
        print(f"ME plant + controller FMU: {me_steps} steps in {stop} s, {plant.state_events} state events, "
              f"{plant.jumps} state jumps reported")
    finally:
        plant.close()
