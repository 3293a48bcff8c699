#!/usr/bin/env python3
"""Wall time of the plant FMU under fmpy: Model Exchange (CVode) beside co-simulation.

1. `fmpy.simulate_fmu` on the plant alone with zero torques, stop time 10 s, CS and ME (CVode at
   two tolerances). The plant alone falls (0.294 s from its default start, the walking gait's fixed
   point): the runs end there, so this is the cost of a short run with one event.
2. 10 s of walking: the plant driven by the controller FMU (its default law, PD + gravity
   compensation) in the Python loop of tests/python/test_model_exchange.py at a 1 ms
   communication step, the plant as ME (CVode between communication points, an event iteration at
   each) and as CS (fmi2DoStep).

Each figure is the median of --repeat runs (after one warm-up). Run after `cargo xtask fmu`:

    python3 scripts/bench_me.py [--repeat 3]
"""
import argparse
import pathlib
import statistics
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))

from fmpy import simulate_fmu  # noqa: E402

from conftest import Slave  # noqa: E402
from test_model_exchange import MeMaster, _closed_loop, _names  # noqa: E402

PLANT = ROOT / "target" / "fmu" / "biped_plant.fmu"
CONTROLLER = ROOT / "target" / "fmu" / "biped_controller.fmu"


def timed(f, repeat):
    f()
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times), max(times), out


def alone(kind, rtol=None):
    def run():
        kw = {} if kind == "CoSimulation" else {"solver": "CVode", "relative_tolerance": rtol}
        r = simulate_fmu(str(PLANT), fmi_type=kind, stop_time=10.0, output_interval=1e-3, output=["q[1]"], **kw)
        return r["time"][-1]
    return run


def walking(kind, tmp, stop=10.0, h=1e-3):
    def run():
        d = pathlib.Path(tempfile.mkdtemp(dir=tmp))
        ctrl = Slave(CONTROLLER, d / "c")
        ctrl.initialise()
        if kind == "CS":
            plant = Slave(PLANT, d / "p")
            plant.initialise()
            vr = plant.vr

            def step(t, dt):
                plant.fmu.doStep(t, dt)
                return True
            get_r, get_i = plant.fmu.getReal, plant.fmu.getInteger
            set_r = plant.fmu.setReal
        else:
            plant = MeMaster(PLANT, d / "p", {})
            vr = plant.vr

            def step(t, dt):
                plant.step(dt)
                return not plant.terminated
            get_r, get_i, set_r = plant.fmu.getReal, plant.fmu.getInteger, plant.fmu.setReal
        _, steps = _closed_loop(lambda ns: get_r([vr[n] for n in ns]), lambda ns: get_i([vr[n] for n in ns]),
                                lambda tau: set_r([vr[n] for n in _names("tau")], tau), step, ctrl, stop, h)
        plant.close()
        ctrl.close()
        return steps
    return run


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print("| run | wall (median, min-max) | result |")
    print("| --- | --- | --- |")
    for name, f in [("plant alone, CS (fmi2DoStep at 1 ms)", alone("CoSimulation")),
                    ("plant alone, ME, CVode rtol 1e-5 (fmpy's default)", alone("ModelExchange", 1e-5)),
                    ("plant alone, ME, CVode rtol 1e-10", alone("ModelExchange", 1e-10))]:
        med, lo, hi, end = timed(f, args.repeat)
        print(f"| {name} | {med:.3f} s ({lo:.3f}-{hi:.3f}) | ends at the fall, t = {end:.6f} s |")
    with tempfile.TemporaryDirectory() as tmp:
        for name, kind in [("10 s walking, plant CS + controller FMU", "CS"),
                           ("10 s walking, plant ME (CVode rtol 1e-10) + controller FMU", "ME")]:
            med, lo, hi, steps = timed(walking(kind, tmp), args.repeat)
            print(f"| {name} | {med:.3f} s ({lo:.3f}-{hi:.3f}) | {steps} steps |")


if __name__ == "__main__":
    main()
