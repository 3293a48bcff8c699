"""A controller written in Python drives the plant FMU through fmpy's FMU2Slave.

The PD law of eq 15 (with the reference gait's parameters, docs/model.md)
runs between communication steps; the plant needs no change to be driven by
a foreign controller.
"""
import sys

import numpy as np

from conftest import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import simulate_plant  # noqa: E402


def test_python_pd_controller_walks_the_plant(plant_fmu, tmp_path):
    res = simulate_plant.walk(plant_fmu, 6.0, 1e-3, tmp_path / "fmu")
    assert not res["fallen"][-1], f"fell: failure {res['failure'][-1]} at {res['time'][-1]}"
    assert res["time"][-1] >= 6.0 - 1e-9
    steps = int(res["step"][-1])
    assert steps >= 4
    # a periodic gait: the step times are regular
    t_coll = res["time"][1:][np.diff(res["step"]) > 0]
    periods = np.diff(t_coll)
    assert len(periods) >= 3
    assert np.ptp(periods) < 0.01, periods
    # it walks downhill, with the hip at a walking height
    assert res["hip_y"][-1] - res["hip_y"][0] > 0.3 * steps
    assert np.min(res["hip_z"]) > 0.7
    # the state on the Poincare section stays near the reference gait's fixed point
    assert abs(res["step_length"][-1] - 0.431) < 0.01, res["step_length"][-1]
    qc = np.array([res[f"qc[{i}]"][-1] for i in range(1, 7)] + [res[f"qdc[{i}]"][-1] for i in range(1, 7)])
    assert np.max(np.abs(qc - np.array(simulate_plant.GAIT_X0))) < 0.05, qc
    # the located collision time lies inside the communication step that reported it
    assert 0.0 < t_coll[-1] - res["t_collision"][-1] <= 1e-3 + 1e-12
    # every phase of the swing occurs
    assert {2, 3} <= set(np.unique(res["phase"]).astype(int))
