"""A third-party controller FMU, written in C outside the project (tests/c/third_party_pd/), drives
the plant FMU through the Rust master `biped simulate`.

The FMU is built here: gcc compiles third_party_pd.c (its own FMI 2.0 CS implementation, with the
GUID of its own modelDescription.xml), and zipfile packs the two into a .fmu. Its law is the plain
PD of eq 15 with the reference gait's gains (scripts/simulate_plant.py, pd_torques), without
gravity compensation. It walks: the project's controller compensates only the difference
g(q; phi) - g(q; phi0), which is zero at its defaults (phi = phi0 = 3 deg), so on this slope the
plain PD is the same law, and the two runs are the same bit for bit.
"""
import ctypes
import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import ROOT, fmu_path, read_csv_columns, run_biped

sys.path.insert(0, str(ROOT / "scripts"))
import simulate_plant  # noqa: E402

SOURCE = ROOT / "tests" / "c" / "third_party_pd"
STOP = 6.0
# every function of the FMI 2.0 CS API (the Rust importer resolves them all)
FMI2_FUNCTIONS = """GetTypesPlatform GetVersion SetDebugLogging Instantiate FreeInstance SetupExperiment
EnterInitializationMode ExitInitializationMode Terminate Reset GetReal GetInteger GetBoolean GetString SetReal
SetInteger SetBoolean SetString GetFMUstate SetFMUstate FreeFMUstate SerializedFMUstateSize SerializeFMUstate
DeSerializeFMUstate GetDirectionalDerivative SetRealInputDerivatives GetRealOutputDerivatives DoStep CancelStep
GetStatus GetRealStatus GetIntegerStatus GetBooleanStatus GetStringStatus""".split()
Q = [f"q[{i}]" for i in range(1, 7)]
QD = [f"qd[{i}]" for i in range(1, 7)]
TAU = [f"tau[{i}]" for i in range(1, 7)]


@pytest.fixture(scope="module")
def pd_fmu(tmp_path_factory):
    """Builds tests/c/third_party_pd into third_party_pd.fmu."""
    gcc = shutil.which("gcc")
    assert gcc, "gcc is needed (scripts/setup.sh installs it)"
    d = tmp_path_factory.mktemp("third_party_pd")
    xml = SOURCE / "modelDescription.xml"
    root = ET.parse(xml).getroot()
    guid, ident = root.get("guid"), root.find("CoSimulation").get("modelIdentifier")
    so = d / f"{ident}.so"
    subprocess.run([gcc, "-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-shared", "-fPIC",
                    f'-DPD_GUID="{guid}"', str(SOURCE / "third_party_pd.c"), "-o", str(so), "-lm"], check=True)
    fmu = d / f"{ident}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(xml, "modelDescription.xml")
        z.write(so, f"binaries/linux64/{ident}.so")
    return {"fmu": fmu, "so": so, "guid": guid}


def test_the_c_controller_is_a_valid_fmi2_cs_fmu_and_computes_eq_15(pd_fmu, slave_factory):
    assert validate_fmu(str(pd_fmu["fmu"])) == []
    lib = ctypes.CDLL(str(pd_fmu["so"]))
    assert [f for f in FMI2_FUNCTIONS if not hasattr(lib, "fmi2" + f)] == []
    md = read_model_description(str(pd_fmu["fmu"]))
    assert [v.name for v in md.modelVariables if v.causality == "input"] == Q + QD
    assert [v.name for v in md.modelVariables if v.causality == "output"] == TAU
    # driven alone through fmpy's FMU2Slave: the torques at the gait's fixed point are eq 15's
    pd = slave_factory(pd_fmu["fmu"])
    pd.initialise()
    x = simulate_plant.GAIT_X0
    pd.set(**dict(zip(Q + QD, x)))
    assert pd.reals("tau") == simulate_plant.pd_torques(x[:6], x[6:])
    pd.fmu.doStep(0.0, 1e-3)
    # misuse is refused, not a crash: a wrong step time, an output set, an unknown value reference
    from fmpy.fmi1 import FMICallException
    for call in (lambda: pd.fmu.doStep(0.5, 1e-3), lambda: pd.fmu.setReal([pd.vr["tau[3]"]], [1.0]),
                 lambda: pd.fmu.getReal([999])):
        with pytest.raises(FMICallException):
            call()
    assert "the FMU is at t = 0.001" in pd.text()


def simulate(controller, out):
    # the PD is tuned for the lean-back gait (its plant values and fixed point)
    r = run_biped("simulate", "--gait", "lean-back", "--plant", str(fmu_path("biped_plant")), "--controller", str(controller),
                  "--stop", str(STOP), "--json", "--out", str(out))
    return json.loads(r.stdout), read_csv_columns(out)


def test_the_rust_master_walks_the_plant_with_the_third_party_controller(pd_fmu, tmp_path):
    summary, rec = simulate(pd_fmu["fmu"], tmp_path / "pd.csv")
    # connected by name: q and qd to the PD (it has no phase or step input), tau back
    conns = [(c["from"], c["name"]) for c in summary["connections"]]
    assert conns == [("plant", n) for n in Q + QD] + [("controller", n) for n in TAU]
    # it walks: no fall, a step every 1.12 s, the gait's step length
    assert not summary["fallen"] and summary["failure"] == 0 and summary["failure_reason"] is None
    assert summary["t_end"] == STOP and summary["steps"] == 5
    assert np.ptp(np.diff(summary["step_times"])) < 0.01 and abs(summary["period_mean"] - 1.12) < 0.01
    assert abs(summary["step_length_mean"] - 0.431) < 0.005
    assert summary["hip_y_end"] - summary["hip_y_start"] > 2.0
    # the torque recorded at every communication point is eq 15 of the plant's state then
    q = np.column_stack([rec[n] for n in Q])
    qd = np.column_stack([rec[n] for n in QD])
    tau = np.column_stack([rec[n] for n in TAU])
    law = np.array([simulate_plant.pd_torques(a, b) for a, b in zip(q, qd)])
    assert np.array_equal(tau, law)


def test_it_is_the_projects_controller_bit_for_bit_where_the_compensation_is_zero(pd_fmu, tmp_path):
    _, pd = simulate(pd_fmu["fmu"], tmp_path / "pd.csv")
    _, ours = simulate(fmu_path("biped_controller"), tmp_path / "ours.csv")
    assert np.all(ours["tau_gc[3]"] == 0.0) and np.all(ours["tau_gc[6]"] == 0.0)
    plant_columns = [n for n in pd if n in ours and not n.startswith("controller.")]
    assert set(Q + QD + TAU + ["step", "hip_y", "t_collision"]) <= set(plant_columns)
    assert len(pd["time"]) == len(ours["time"]) == int(STOP * 1000) + 1
    assert all(np.array_equal(pd[n], ours[n]) for n in plant_columns)
