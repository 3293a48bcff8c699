"""target/fmu/biped_walk.ssp (written by `cargo xtask fmu`) run by fmpy.ssp.simulate_ssp.

fmpy 0.3.32's SSP support is experimental. What its master does (fmpy/ssp/simulation.py), and
what follows for this system (docs/robustness.md, "Masters and third-party controllers"):

* Jacobi, not Gauss-Seidel: at every communication point each component, in document order,
  takes its inputs from its connectors, steps, and its outputs are read; the connections are
  applied only after all have stepped. The plant therefore steps over [t, t + h] with the torque
  the controller computed from the plant's state at t - h: one communication step of delay that
  the Rust master (Gauss-Seidel, plant outputs -> controller -> plant inputs, then both step)
  does not have. The component order does not matter.
* Every connector starts at 0.0, not at the FMU's start or initial value: the controller's first
  step gets phase = 0, which it refuses (fmi2SetInteger -> fmi2Error), so simulate_ssp cannot run
  the system as it is. The work-around below gives each connector its FMU's value after
  initialisation (an input the value of the output it is connected to, once that FMU is
  initialised; otherwise its own start value).
* It ignores the SSD's DefaultExperiment, ParameterBindings and annotations: stop time and step
  are arguments (the step is read here from the SSD's master annotation).
* Time is accumulated (time += h) and the loop runs while time < stop: one step more than
  stop / h can happen; the row labelled `time` holds the values at time + h.
* fmi2Discard (a fall) raises FMICallException.

The deviation from the Rust master is the one-step delay of the torque, a perturbation of first
order in h: the test checks that it is small at h = 1 ms and halves with h.
"""
import copy
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from lxml import etree

import fmpy.ssp.simulation as fmpy_ssp
from fmpy.ssp.ssd import read_ssd
from conftest import read_csv_columns, run_biped, ssp_path

SSD_NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "biped": "urn:biped-cosim:ssp:master",
          "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}
STOP = 4.0
Q = [f"q[{i}]" for i in range(1, 7)] + [f"qd[{i}]" for i in range(1, 7)]
SECTION = [f"qc[{i}]" for i in range(1, 7)] + [f"qdc[{i}]" for i in range(1, 7)]


@pytest.fixture(scope="module")
def ssp(tmp_path_factory):
    """The SSP, its SSD (as fmpy reads it, validated against the SSP 1.0 schema), the XML tree
    and the model descriptions of the FMUs it holds."""
    path = ssp_path()
    d = tmp_path_factory.mktemp("ssp")
    with zipfile.ZipFile(path) as z:
        z.extractall(d)
        tree = etree.fromstring(z.read("SystemStructure.ssd"))
    ssd = read_ssd(str(path), validate=True)
    mds = {c.name: read_model_description(str(d / c.source)) for c in ssd.system.elements}
    return {"path": path, "ssd": ssd, "tree": tree, "md": mds, "dir": d}


def master_step(tree) -> float:
    m = tree.find("ssd:System/ssd:Annotations/ssc:Annotation/biped:Master", SSD_NS)
    assert m is not None and m.get("algorithm") == "gauss-seidel" and m.get("order") == "plant controller"
    return float(m.get("stepSize"))


def test_ssd_connects_every_output_to_the_input_of_the_same_name(ssp):
    system = ssp["ssd"].system
    assert [(c.name, c.source) for c in system.elements] == [
        ("plant", "resources/biped_plant.fmu"), ("controller", "resources/biped_controller.fmu")]
    ports = {name: [v for v in md.modelVariables if v.causality in ("input", "output")]
             for name, md in ssp["md"].items()}
    # every input and output of each FMU is a connector, in the FMU's order, of its kind
    for c in system.elements:
        assert [(k.name, k.kind) for k in c.connectors] == [(v.name, v.causality) for v in ports[c.name]]
    # the connections, worked out here from the two modelDescription.xml files
    expected = []
    for a, b in (("plant", "controller"), ("controller", "plant")):
        inputs_b = {v.name: v.type for v in ports[b] if v.causality == "input"}
        for v in ports[a]:
            if v.causality == "output" and v.name in inputs_b:
                assert inputs_b[v.name] == v.type
                expected.append((a, v.name, b, v.name))
    fed = {(e, n) for _, _, e, n in expected}
    for c in system.elements:
        expected += [(None, v.name.replace("[", "_").rstrip("]"), c.name, v.name) for v in ports[c.name]
                     if v.causality == "input" and (c.name, v.name) not in fed]
    got = [(k.startElement, k.startConnector, k.endElement, k.endConnector) for k in system.connections]
    assert got == expected
    names = {n for _, n, _, _ in got}
    assert set(Q) | {"phase", "step"} | {f"tau[{i}]" for i in range(1, 7)} <= names
    assert sum(1 for a, _, b, _ in got if (a, b) == ("plant", "controller")) == 14
    assert sum(1 for a, _, b, _ in got if (a, b) == ("controller", "plant")) == 6
    # the unconnected plant inputs d[i] are the system's inputs, named without brackets (d_i)
    assert [k.name for k in system.connectors] == [f"d_{i}" for i in range(1, 7)]
    # the fixed step of the master annotation is the FMUs' default step
    h = master_step(ssp["tree"])
    assert all(float(md.defaultExperiment.stepSize) == h for md in ssp["md"].values())


def test_ssd_validates_against_the_ssp_1_0_schema_that_fmpy_ships(ssp):
    """fmpy's copy of SystemStructureDescription.xsd (SSP 1.0), loaded here with lxml: the SSD
    validates, and the test can fail (a second ssd:Annotations element does not)."""
    import fmpy.ssp
    schema_dir = Path(fmpy.ssp.__file__).parent / "schema"
    schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd")))
    assert schema.validate(ssp["tree"]), schema.error_log
    broken = copy.deepcopy(ssp["tree"])
    system = broken.find("ssd:System", SSD_NS)
    system.append(copy.deepcopy(system.find("ssd:Annotations", SSD_NS)))
    assert not schema.validate(broken)


def test_omsimulator_reads_the_fixed_step_master_from_the_first_annotation(ssp):
    """OMSimulator takes the kind of a system from the first ssc:Annotation of its one
    ssd:Annotations element: org.openmodelica with a FixedStepMaster at the master's step."""
    tree = ssp["tree"]
    annotations = tree.findall("ssd:System/ssd:Annotations", SSD_NS)
    assert len(annotations) == 1
    first = annotations[0].find("ssc:Annotation", SSD_NS)
    assert first.get("type") == "org.openmodelica"
    master = first.find("oms:Annotations/oms:SimulationInformation/oms:FixedStepMaster", SSD_NS)
    assert master is not None and master.get("description") == "oms-ma"
    assert float(master.get("stepSize")) == master_step(tree)
    assert float(master.get("absoluteTolerance")) > 0 and float(master.get("relativeTolerance")) > 0
    # every connector of a connection is named without brackets where it is the system's
    for k in ssp["ssd"].system.connections:
        if k.startElement is None:
            assert "[" not in k.startConnector and "." not in k.startConnector


def test_fmpy_as_it_is_stops_at_the_first_step_on_phase_zero(ssp, monkeypatch):
    """Documents the limitation: connectors start at 0.0, and phase = 0 is refused."""
    made = []
    instantiate = fmpy_ssp.instantiate_fmu

    def keep(component, *args, **kwargs):
        instantiate(component, *args, **kwargs)
        made.append(component)

    monkeypatch.setattr(fmpy_ssp, "instantiate_fmu", keep)
    try:
        with pytest.raises(FMICallException) as e:
            fmpy_ssp.simulate_ssp(str(ssp["path"]), stop_time=0.01, step_size=master_step(ssp["tree"]))
        assert e.value.function == "fmi2SetInteger"
        assert [c.name for c in made] == ["plant", "controller"]
    finally:
        for c in made:
            fmpy_ssp.free_fmu(c)


def initial_values_from_the_fmus(monkeypatch):
    """The work-around: after fmpy initialises a component, each of its connectors takes the FMU's
    value (an input: the value of the connector it is connected from, if that component is
    initialised already, else the FMU's start value; an output: its initial value)."""
    instantiate = fmpy_ssp.instantiate_fmu

    def instantiate_and_take_values(component, *args, **kwargs):
        instantiate(component, *args, **kwargs)
        system = component.parent
        elements = {e.name: e for e in system.elements}
        for c in component.connectors:
            value = None
            if c.kind == "input":
                for k in system.connections:
                    src = elements.get(k.startElement)
                    if k.endElement == component.name and k.endConnector == c.name and hasattr(src, "fmu"):
                        value = next(s.value for s in src.connectors if s.name == k.startConnector)
            c.value = fmpy_ssp.get_value(component, c.name) if value is None else value

    monkeypatch.setattr(fmpy_ssp, "instantiate_fmu", instantiate_and_take_values)


def fmpy_jacobi_by_hand(ssp, factory, stop, h):
    """fmpy's algorithm as read in fmpy/ssp/simulation.py, with FMU2Slave and the work-around's
    initial values: returns the plant's [q, qd] after every step."""
    plant = factory(ssp["dir"] / "resources" / "biped_plant.fmu")
    ctrl = factory(ssp["dir"] / "resources" / "biped_controller.fmu")
    plant.initialise()
    ctrl.initialise()
    vrs = lambda s, names: [s.vr[n] for n in names]  # noqa: E731
    tau = [f"tau[{i}]" for i in range(1, 7)]
    x, ints = plant.real(*Q), plant.fmu.getInteger(vrs(plant, ["phase", "step"]))
    u = plant.real(*tau)  # the plant's own start values: the controller is not initialised yet
    rows, t = [], 0.0
    while t < stop:
        plant.fmu.setReal(vrs(plant, tau), u)
        plant.fmu.doStep(t, h)
        ctrl.fmu.setReal(vrs(ctrl, Q), x)
        ctrl.fmu.setInteger(vrs(ctrl, ["phase", "step"]), ints)
        ctrl.fmu.doStep(t, h)
        x, ints, u = plant.real(*Q), plant.fmu.getInteger(vrs(plant, ["phase", "step"])), ctrl.real(*tau)
        rows.append(x)
        t += h
    return np.array(rows)


def collisions(step, t_collision, section):
    """(located times, states just after) of the ground collisions in a recording."""
    i = np.nonzero(np.diff(step) > 0)[0] + 1
    return t_collision[i], section[i]


def deviation_from_the_rust_master(ssp, tmp_path, h):
    res = fmpy_ssp.simulate_ssp(str(ssp["path"]), stop_time=STOP, step_size=h)
    out = tmp_path / f"rust_{h}.csv"
    run_biped("simulate", "--gait", "lean-back", "--plant", str(ssp["dir"] / "resources" / "biped_plant.fmu"),
              "--controller", str(ssp["dir"] / "resources" / "biped_controller.fmu"),
              "--stop", str(STOP), "--step", repr(h), "--out", str(out))
    ref = read_csv_columns(out)
    t_f, x_f = collisions(res["plant.step"], res["plant.t_collision"], np.column_stack([res["plant." + n] for n in SECTION]))
    t_r, x_r = collisions(ref["step"], ref["t_collision"], np.column_stack([ref[n] for n in SECTION]))
    assert len(t_f) == len(t_r) >= 3, (t_f, t_r)
    return res, np.max(np.abs(t_f - t_r)), np.max(np.abs(x_f - x_r))


def test_fmpy_walks_the_ssp_and_deviates_from_the_rust_master_by_one_step_of_delay(ssp, monkeypatch, tmp_path,
                                                                                   slave_factory):
    initial_values_from_the_fmus(monkeypatch)
    h = master_step(ssp["tree"])
    res, dt, dx = deviation_from_the_rust_master(ssp, tmp_path, h)
    # it walks: no exception (a fall would raise), not fallen, three steps, downhill
    assert not res["plant.fallen"].any() and int(res["plant.failure"][-1]) == 0
    assert res["plant.step"][-1] == 3
    assert res["plant.hip_y"][-1] - res["plant.hip_y"][0] > 1.0
    assert res["time"][-1] + h >= STOP - 1e-9
    # fmpy does what its source says: the hand-written Jacobi loop is the same bit for bit
    by_hand = fmpy_jacobi_by_hand(ssp, slave_factory, STOP, h)
    assert np.array_equal(by_hand, np.column_stack([res["plant." + n] for n in Q]))
    # one step of delay moves the collisions by less than a step, the state after them by < 5e-3
    print(f"h = {h}: collision times within {dt:.2e} s, states after them within {dx:.2e}")
    assert dt < h and dx < 5e-3
    # and it is a first-order effect: half the step, half the deviation
    _, dt2, dx2 = deviation_from_the_rust_master(ssp, tmp_path, h / 2)
    print(f"h = {h / 2}: collision times within {dt2:.2e} s, states after them within {dx2:.2e}")
    assert 1.6 < dt / dt2 < 2.5 and 1.6 < dx / dx2 < 2.5


def test_the_system_inputs_carry_a_disturbance_to_the_plant(ssp, monkeypatch):
    """The plant's d[i], which no output feeds, are the system's inputs d_i: simulate_ssp's `input`
    functions reach them (one step later, as every connection)."""
    initial_values_from_the_fmus(monkeypatch)
    h = master_step(ssp["tree"])
    pulse = lambda t: 5.0 if 1.0 <= t < 1.1 else 0.0  # noqa: E731
    calm = fmpy_ssp.simulate_ssp(str(ssp["path"]), stop_time=2.0, step_size=h)
    kicked = fmpy_ssp.simulate_ssp(str(ssp["path"]), stop_time=2.0, step_size=h, input={"d_3": pulse})
    assert np.array_equal(kicked["plant.d[3]"], [pulse(t) for t in kicked["time"]])
    assert not kicked["plant.d[1]"].any() and not calm["plant.d[3]"].any()
    # row k holds the state at time[k] + h: the plant first feels the pulse in the step after 1.0
    first = int(np.argmax(kicked["plant.d[3]"] > 0))
    same = np.column_stack([kicked["plant." + n] for n in Q]) == np.column_stack([calm["plant." + n] for n in Q])
    assert same[:first + 1].all() and not same[first + 1].all()
    assert not kicked["plant.fallen"].any()
