#!/usr/bin/env python3
"""The sweep performance targets of issue 16, measured back to back (docs/benchmarks.md).

For each of --pairs pairs: `biped sweep SPEC --threads 2` and then `python -m biped_sweep SPEC`
(a LocalCluster of 2 workers); then --one-thread runs of `biped sweep SPEC --threads 1`. Prints
each run's `wall_time_s` (the runs, without the plots), the process's wall and CPU time (children
included), and the three ratios: the two-thread wall against the 30 s target, the parallel
efficiency of 2 threads against 1 (every pairing of one-thread with two-thread runs), and
dask / threads per pair. Checks that every table (CSV and Parquet) is the same bytes. The machine's
speed drifts, so compare runs of one series only. Run after `cargo build --release -p biped` and
`bash scripts/setup.sh` (the venv with dask):

    .venv/bin/python scripts/bench_sweeps.py [--spec examples/sweeps/basin.toml] [--pairs 3] [--one-thread 2]
"""
import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIPED = ROOT / "target" / "release" / "biped"


def run(args, out):
    """Runs a sweep command writing to `out`: (its JSON summary, process wall s, children's CPU s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([*args, "--out", str(out), "--json", "--quiet"], cwd=ROOT, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        sys.exit(f"{' '.join(map(str, args))} failed ({p.returncode}): {p.stderr.strip()}")
    summary = json.loads([line for line in p.stdout.splitlines() if line.startswith("{")][-1])
    return summary, wall, after.ru_utime - before.ru_utime


def main() -> int:
    a = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    a.add_argument("--spec", default="examples/sweeps/basin.toml")
    a.add_argument("--pairs", type=int, default=3)
    a.add_argument("--one-thread", type=int, default=2)
    o = a.parse_args()
    if not BIPED.is_file():
        sys.exit(f"no {BIPED}: cargo build --release -p biped")
    python = [sys.executable, "-m", "biped_sweep"]  # the venv's python: python/ is on its path
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench_sweeps-"))
    load = lambda: " ".join(pathlib.Path("/proc/loadavg").read_text().split()[:3])  # noqa: E731
    print(f"spec {o.spec}, {os.cpu_count()} cores, {time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime())} UTC")
    tables, two, one, ratios = [], [], [], []
    for i in range(o.pairs):
        print(f"pair {i + 1} (load average {load()})")
        t, tw, tu = run([BIPED, "sweep", o.spec, "--threads", "2"], tmp / f"threads{i}")
        d, dw, du = run(python + [o.spec], tmp / f"dask{i}")
        two.append(t["wall_time_s"])
        ratios.append(d["wall_time_s"] / t["wall_time_s"])
        tables += [t, d]
        print(f"  biped sweep --threads 2: wall_time_s {t['wall_time_s']:.2f} s (process {tw:.2f} s, user {tu:.2f} s)")
        print(f"  biped_sweep LocalCluster: wall_time_s {d['wall_time_s']:.2f} s (process {dw:.2f} s, user {du:.2f} s)"
              f"  dask / threads {ratios[-1]:.3f}")
    for i in range(o.one_thread):
        t, tw, tu = run([BIPED, "sweep", o.spec, "--threads", "1"], tmp / f"one{i}")
        one.append(t["wall_time_s"])
        tables.append(t)
        print(f"one thread {i + 1} (load average {load()}): wall_time_s {t['wall_time_s']:.2f} s (user {tu:.2f} s)")
    for kind in ("table", "parquet"):
        data = {pathlib.Path(s[kind]).read_bytes() for s in tables if s.get(kind)}
        print(f"every {kind}: {'the same bytes' if len(data) == 1 else f'{len(data)} DIFFERENT contents'}")
    counts = {k: tables[0][k] for k in ("runs", "converged", "walking", "fell", "error")}
    print(f"outcomes {counts}")
    if two:
        print(f"2 threads: {min(two):.2f}-{max(two):.2f} s (target: at most 30 s)")
        print(f"dask / threads: {min(ratios):.3f}-{max(ratios):.3f} (target: at most 1.1)")
    if two and one:
        eff = [w1 / (2 * w2) for w1 in one for w2 in two]
        print(f"efficiency 2 vs 1 thread: {min(eff):.3f}-{max(eff):.3f} (target: at least 0.9)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
