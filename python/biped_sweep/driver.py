"""The client side: check the spec, cut it into chunks, run them on a dask cluster, write the
table in run order, draw the plots, summarise."""

import contextlib
import hashlib
import json
import os
import pathlib
import subprocess
import sys
import time
import tomllib

from .chunks import estimated_run_seconds, plan_chunks
from .worker import biped_binary, run_chunk


class SweepError(Exception):
    """The spec was refused, or a chunk failed on every try."""


def _biped(*args: str) -> dict:
    """`biped ARGS` (its last stdout line is JSON); a SweepError with biped's message if it fails."""
    p = subprocess.run([biped_binary(), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        message = p.stderr.strip().removeprefix("biped: error: ")
        raise SweepError(message or f"biped {' '.join(args)} exited with {p.returncode}")
    return json.loads(p.stdout.strip().splitlines()[-1])


# The LocalCluster's housekeeping, turned down: its workers run one `biped` process each and
# their Python threads only wait for it, but by default each process samples its threads for
# dask's profiler every 10 ms and checks its event loop every 20 ms and its memory every 100 ms.
# Idle, a LocalCluster of 2 workers used 2.8 s of CPU in 20 s with the defaults and 0.3 s with
# these (docs/benchmarks.md), CPU that the runs need on a machine with one worker per core. The
# nannies pass the config on to their workers. A cluster at --scheduler keeps its own config.
QUIET_CLUSTER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


@contextlib.contextmanager
def _client(scheduler: str | None, n_workers: int | None):
    """A dask Client of the cluster at `scheduler`, or of a LocalCluster on 127.0.0.1 with one
    single-threaded worker process per core (`n_workers` to choose another count)."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as c:
            yield c
        return
    n = n_workers or os.cpu_count() or 1
    with dask.config.set(QUIET_CLUSTER), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address=None) as cluster, Client(cluster) as c:
        yield c


def _fmus(spec_text: str, spec_path: pathlib.Path) -> tuple[str, int, dict]:
    """The spec's engine, its steps, and for FMU specs the archives' bytes by role (the paths are
    relative to the working directory, as for `biped sweep`)."""
    run = tomllib.loads(spec_text).get("run", {})
    engine = run.get("engine", "in-process")
    fmus = {}
    if engine == "fmu":
        for role in ("plant", "controller"):
            path = run.get(f"{role}_fmu")
            if path:
                fmus[role] = pathlib.Path(path).read_bytes()
    return engine, int(run.get("steps", 1)), fmus


def run_sweep(spec, out=None, scheduler: str | None = None, *, n_workers: int | None = None,
              chunk_runs: int | None = None, max_unpacked_mib: int | None = None,
              progress=None) -> dict:
    """Runs the sweep `spec` on dask and returns the summary of `biped sweep --json` (with
    `threads` the cluster's worker threads) plus `workers`, `chunks` and `scheduler`.
    `progress(done, total)` is called as chunks finish."""
    spec = pathlib.Path(spec)
    text = spec.read_text()
    mib = [] if max_unpacked_mib is None else ["--max-unpacked-mib", str(max_unpacked_mib)]
    # refused before any run, with the line, exactly as biped sweep refuses it
    runs = _biped("sweep", str(spec), "--check", "--json", *mib)["runs"]
    engine, steps, fmus = _fmus(text, spec)
    out = pathlib.Path(out) if out is not None else pathlib.Path("out/sweeps") / (spec.stem or "sweep")
    key = hashlib.sha256(text.encode())
    for role, data in sorted(fmus.items()):
        key.update(role.encode() + hashlib.sha256(data).digest())
    key.update(repr(max_unpacked_mib).encode())
    with _client(scheduler, n_workers) as client:
        client.wait_for_workers(1)
        nthreads = client.nthreads()
        threads = sum(nthreads.values())
        chunks = plan_chunks(runs, threads, estimated_run_seconds(engine, steps), chunk_runs)
        clock = time.perf_counter()
        # the FMUs go to every worker once, not with each chunk
        shipped = {role: client.scatter(data, broadcast=True, hash=True) for role, data in fmus.items()}
        futures = [client.submit(run_chunk, text, shipped, a, b, max_unpacked_mib,
                                 key=f"biped-chunk-{key.hexdigest()[:16]}-{a}-{b}", pure=True, retries=2)
                   for a, b in chunks]
        # each chunk's rows are fetched as it finishes, so that a worker that dies later loses
        # only its running and queued chunks, not finished ones
        from distributed import as_completed
        index = {f.key: i for i, f in enumerate(futures)}
        parts = [None] * len(futures)
        try:
            for done, (f, part) in enumerate(as_completed(futures, with_results=True), 1):
                parts[index[f.key]] = part
                f.release()
                if progress:
                    progress(done, len(futures))
        except Exception as e:  # a chunk failed on every try: say which
            raise SweepError(f"{spec}: {e}") from e
        address = client.scheduler.address
    headers = {h for h, _ in parts}
    if len(headers) != 1:
        raise SweepError(f"{spec}: the chunks' tables have different headers (different biped builds?)")
    out.mkdir(parents=True, exist_ok=True)
    table = out / "table.csv"
    table.write_bytes(headers.pop() + b"".join(rows for _, rows in parts))
    wall = time.perf_counter() - clock
    drawn = _biped("sweep", str(spec), "--plots-from", str(table), "--out", str(out), "--json", *mib)
    if drawn["runs"] != runs:
        raise SweepError(f"{table}: {drawn['runs']} rows, not {runs}")
    summary = {k: drawn[k] for k in ("runs", "converged", "walking", "fell", "error")}
    summary.update(wall_time_s=wall, runs_per_second=runs / wall if wall > 0 else 0.0, threads=threads,
                   table=str(table), parquet=drawn["parquet"], plots=drawn["plots"], workers=len(nthreads), chunks=len(chunks),
                   scheduler=scheduler or f"LocalCluster at {address}")
    return summary


def print_summary(s: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(s, separators=(",", ":")))
        return
    print(f"{s['runs']} runs in {s['wall_time_s']:.2f} s on {s['workers']} workers, {s['threads']} threads "
          f"({s['runs_per_second']:.1f} runs/s, {s['chunks']} chunks): {s['converged']} converged, "
          f"{s['walking']} walking, {s['fell']} fell, {s['error']} errors")
    print(f"wrote {s['table']}")
    print(f"wrote {s['parquet']}")
    for p in s["plots"]:
        print(f"wrote {p}")


def stderr_progress(done: int, total: int) -> None:
    """`biped_sweep: K/N chunks done` on stderr: updated in place on a terminal (ended by a newline
    with the last chunk), one line per chunk otherwise (a batch job's log)."""
    line = f"biped_sweep: {done}/{total} chunks done"
    if sys.stderr.isatty():
        print("\r" + line, end="\n" if done == total else "", file=sys.stderr, flush=True)
    else:
        print(line, file=sys.stderr, flush=True)
