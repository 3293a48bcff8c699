"""python -m biped_sweep (python/biped_sweep): a sweep on dask gives the table of `biped sweep`, byte
for byte, through a real `dask scheduler` and two `dask worker` processes on 127.0.0.1 (started
here, torn down at the end), when a worker is killed in the middle, and for any chunking."""
import hashlib
import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import ROOT, run_biped

DASK = str(pathlib.Path(sys.executable).parent / "dask")
distributed = pytest.importorskip("distributed")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """`dask scheduler` and N `dask worker` processes (no nanny: killing one kills the worker)."""

    def __init__(self, tmp: pathlib.Path, workers: int = 2):
        self.tmp = tmp
        self.address = f"tcp://127.0.0.1:{free_port()}"
        self.procs, self.workers = [], []
        port = self.address.rsplit(":", 1)[1]
        self.scheduler = self._start([DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"])
        self.workers = [self._start([DASK, "worker", self.address, "--name", f"w{i}", "--host", "127.0.0.1",
                                     "--nthreads", "1",
                                     "--no-nanny", "--no-dashboard", "--local-directory", str(tmp / f"w{i}")])
                        for i in range(workers)]
        with distributed.Client(self.address, timeout=60) as c:
            c.wait_for_workers(workers, timeout=60)

    def _start(self, args):
        log = open(self.tmp / f"proc{len(self.procs)}.log", "w")
        p = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, cwd=self.tmp)
        self.procs.append(p)
        return p

    def close(self):
        # the workers first: one whose scheduler is gone waits for it before it exits
        for group in (self.workers, [self.scheduler]):
            for p in group:
                if p.poll() is None:
                    p.terminate()
            for p in group:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


def fmu_spec(tmp: pathlib.Path, plant_fmu, controller_fmu, points: int = 8) -> pathlib.Path:
    """A small basin grid through the FMUs (points x points runs of 15 steps)."""
    spec = tmp / "basin_fmu.toml"
    spec.write_text(f"""
[run]
engine = "fmu"
plant_fmu = "{plant_fmu}"
controller_fmu = "{controller_fmu}"
gait = "lean-back"
steps = 15

[[vary]]
name = "plant.qd0[2]"
offset = [-0.02, 0.02]
points = {points}

[[vary]]
name = "plant.qd0[3]"
offset = [-0.15, 0.15]
points = {points}

[classify]
reference = "fixed-point"
""")
    return spec


def random_spec(tmp: pathlib.Path) -> pathlib.Path:
    """A seeded Monte Carlo in process: 40 plants with m[3] and I[3] within 10 %."""
    spec = tmp / "mc.toml"
    spec.write_text("""
[run]
engine = "in-process"
law = "pd"
steps = 10

[sampling]
method = "random"
runs = 40
seed = 7

[[vary]]
name = "plant.m[3]"
scale = [0.9, 1.1]

[[vary]]
name = "plant.I[3]"
scale = [0.9, 1.1]
""")
    return spec


def reference(spec: pathlib.Path, out: pathlib.Path, threads: int = 2) -> dict:
    """`biped sweep SPEC` on `threads` threads (built by cargo if need be): the reference table."""
    p = run_biped("sweep", str(spec), "--threads", str(threads), "--out", str(out), "--json", "--quiet")
    return json.loads(p.stdout)


def biped_sweep(spec, out, *args):
    return [sys.executable, "-m", "biped_sweep", str(spec), "--out", str(out), "--json", *args]


def run_dask(spec, out, *args) -> dict:
    p = subprocess.run(biped_sweep(spec, out, *args), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_chunks_cover_the_runs_in_order_and_are_long_enough():
    from biped_sweep import plan_chunks
    from biped_sweep.chunks import MIN_CHUNK_SECONDS
    for runs, threads, cost in [(10000, 2, 0.003), (7, 2, 0.01), (400, 4, 0.015), (1, 8, 1.0)]:
        chunks = plan_chunks(runs, threads, cost)
        assert chunks[0][0] == 0 and chunks[-1][1] == runs
        assert all(a < b and b == c for (a, b), (c, _) in zip(chunks, chunks[1:] + [(runs, None)]))
        if len(chunks) > 1:
            assert (chunks[0][1] - chunks[0][0]) * cost >= MIN_CHUNK_SECONDS
    assert plan_chunks(10, 2, 1.0, chunk_runs=3) == [(0, 3), (3, 6), (6, 9), (9, 10)]


def test_a_sweep_on_a_scheduler_and_two_workers_is_the_table_of_biped_sweep(cluster, tmp_path, plant_fmu,
                                                                             controller_fmu):
    spec = fmu_spec(tmp_path, plant_fmu, controller_fmu)
    ref = reference(spec, tmp_path / "ref")
    got = run_dask(spec, tmp_path / "dask", "--scheduler", cluster.address, "--chunk-runs", "7")
    table = pathlib.Path(got["table"])
    assert table.read_bytes() == pathlib.Path(ref["table"]).read_bytes()
    # and the Parquet beside it, byte for byte too
    assert pathlib.Path(got["parquet"]).read_bytes() == pathlib.Path(ref["parquet"]).read_bytes()
    assert pathlib.Path(got["parquet"]).parent == table.parent
    # the summary of biped sweep --json, with threads the cluster's and a few more fields
    assert set(ref) <= set(got)
    assert {k: got[k] for k in ("runs", "converged", "walking", "fell", "error")} == \
           {k: ref[k] for k in ("runs", "converged", "walking", "fell", "error")}
    assert (got["threads"], got["workers"], got["chunks"], got["scheduler"]) == (2, 2, 10, cluster.address)
    assert got["runs"] == 64 and got["converged"] > 0 and got["fell"] > 0
    # the same plots, drawn from the assembled table
    assert [pathlib.Path(p).name for p in got["plots"]] == [pathlib.Path(p).name for p in ref["plots"]]
    for p, q in zip(got["plots"], ref["plots"]):
        if p.endswith(".svg"):
            assert pathlib.Path(p).read_bytes() == pathlib.Path(q).read_bytes()
    # each worker unpacked each FMU once, into a folder named by the archive's SHA-256
    hashes = {hashlib.sha256(pathlib.Path(f).read_bytes()).hexdigest() for f in (plant_fmu, controller_fmu)}
    for i in range(2):
        unpacked = [d for d in (tmp_path / f"w{i}").rglob("biped_sweep/unpacked/*") if d.is_dir()]
        assert {d.name for d in unpacked} == hashes, unpacked


def test_a_worker_killed_in_the_middle_loses_nothing(cluster, tmp_path, plant_fmu, controller_fmu):
    spec = fmu_spec(tmp_path, plant_fmu, controller_fmu, points=10)
    ref = reference(spec, tmp_path / "ref")
    p = subprocess.Popen(biped_sweep(spec, tmp_path / "dask", "--scheduler", cluster.address, "--chunk-runs", "5"),
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # wait for the first chunk to finish: 19 of 20 are still to do, both workers busy
        seen = []
        for line in p.stderr:
            seen.append(line)
            if "chunks done" in line:
                break
        done, total = map(int, seen[-1].split()[1].split("/"))
        assert p.poll() is None and done < total, "".join(seen)
        # kill w0 while it runs a chunk
        with distributed.Client(cluster.address, timeout=30) as c:
            w0 = next(a for a, w in c.scheduler_info()["workers"].items() if w["name"] == "w0")
            deadline = time.monotonic() + 60
            while not c.processing().get(w0) and time.monotonic() < deadline:
                time.sleep(0.05)
            assert c.processing().get(w0), "w0 never ran a chunk"
        victim = cluster.workers[0]
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=10)
        out, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, "".join(seen) + err
    got = json.loads(out)
    assert pathlib.Path(got["table"]).read_bytes() == pathlib.Path(ref["table"]).read_bytes()
    assert got["runs"] == 100 and got["error"] == 0
    with distributed.Client(cluster.address, timeout=30) as c:
        assert len(c.nthreads()) == 1, "the killed worker is gone"


def test_the_table_does_not_depend_on_the_chunks_or_the_workers(cluster, tmp_path):
    spec = random_spec(tmp_path)
    ref = reference(spec, tmp_path / "ref", threads=1)
    expected = pathlib.Path(ref["table"]).read_bytes()
    assert expected.count(b"\n") == 41
    for n, args in enumerate([["--scheduler", cluster.address, "--chunk-runs", "3"],
                              ["--scheduler", cluster.address, "--chunk-runs", "40"],
                              ["--workers", "2", "--chunk-runs", "6"]]):  # a LocalCluster
        got = run_dask(spec, tmp_path / f"dask{n}", *args)
        assert pathlib.Path(got["table"]).read_bytes() == expected, args
    assert got["scheduler"].startswith("LocalCluster at tcp://127.0.0.1:")


def test_a_bad_spec_is_refused_before_any_run_naming_the_line(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('[run]\nengine = "in-process"\nlaw = "pd"\nsteps = 5\n\n[[vary]]\nname = "robot.m[3]"\nvalues = [1.0]\n')
    # refused before the client connects: there is no scheduler at this address
    p = subprocess.run(biped_sweep(spec, tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{free_port()}"), cwd=ROOT,
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=120)
    assert p.returncode == 1
    assert "line 7" in p.stderr and "robot.m[3]" in p.stderr, p.stderr
    assert not (tmp_path / "out").exists()
