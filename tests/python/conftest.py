"""Shared fixtures: the FMUs built by `cargo xtask fmu`, and a logging FMU2Slave factory."""
import os
import pathlib
import shutil
import subprocess
from ctypes import byref

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE, \
    fmi2CallbackFreeMemoryTYPE, calloc, free
from fmpy.logging import addLoggerProxy

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = ROOT / "target" / "fmu"


def fmu_path(identifier: str) -> pathlib.Path:
    path = FMU_DIR / f"{identifier}.fmu"
    if not path.exists():
        subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True)
    return path


def ssp_path(name: str = "biped_walk") -> pathlib.Path:
    """target/fmu/<name>.ssp, written by `cargo xtask fmu` with the FMUs."""
    path = FMU_DIR / f"{name}.ssp"
    if not path.exists():
        subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True)
    return path


def biped_command() -> list:
    """The Rust master `biped`: $BIPED_BIN if set (scripts/test.sh sets it to the binary cargo test
    has just built, the one the dask workers run too), else `cargo run --release` (built if absent
    or out of date)."""
    binary = os.environ.get("BIPED_BIN")
    return [binary] if binary else ["cargo", "run", "--quiet", "--release", "-p", "biped", "--"]


def run_biped(*args: str, **kwargs) -> subprocess.CompletedProcess:
    """Runs the Rust master `biped ARGS` (see `biped_command`), its stdout captured."""
    kwargs.setdefault("stdout", subprocess.PIPE)
    return subprocess.run([*biped_command(), *args], cwd=ROOT, check=True, text=True, **kwargs)


def read_csv_columns(path) -> dict:
    """A CSV with a header row as {column: numpy array}."""
    import csv
    import numpy as np
    with open(path) as f:
        rows = list(csv.reader(f))
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(rows[0])}


@pytest.fixture(scope="session")
def plant_fmu() -> pathlib.Path:
    return fmu_path("biped_plant")


@pytest.fixture(scope="session")
def controller_fmu() -> pathlib.Path:
    return fmu_path("biped_controller")


# fmpy's addLoggerProxy keeps ONE global C pointer to the Python logger it was last given, which
# fmpy's default callbacks (simulate_fmu) also call through. A logger that is garbage-collected
# leaves it dangling and the next FMU that logs crashes the interpreter, so every logger installed
# here lives as long as the test session.
_LOGGERS_KEPT_ALIVE = []


class Slave:
    """An FMU2Slave with a logger that keeps every message, and name-based access."""

    def __init__(self, path: pathlib.Path, tmpdir: pathlib.Path):
        self.md = read_model_description(str(path))
        self.unzipdir = extract(str(path), unzipdir=str(tmpdir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.var = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []

        def logger(_env, _name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._callbacks = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))
        _LOGGERS_KEPT_ALIVE.append((self._callbacks, self._logger, self))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="test")
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)

    def initialise(self, **reals):
        """setupExperiment at t = 0, then initialisation mode with the given Real start values."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**reals)
        self.fmu.exitInitializationMode()

    def set(self, **values):
        for name, value in values.items():
            self.fmu.setReal([self.vr[name]], [value])

    def real(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def reals(self, prefix):
        return self.real(*[f"{prefix}[{i}]" for i in range(1, 7)])

    def text(self) -> str:
        return "\n".join(m for _, _, m in self.messages)

    def close(self):
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


@pytest.fixture
def slave_factory(tmp_path):
    made = []

    def make(path):
        d = tmp_path / f"fmu{len(made)}"
        d.mkdir()
        s = Slave(path, d)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()
