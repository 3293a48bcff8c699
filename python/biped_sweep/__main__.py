"""python -m biped_sweep SPEC --out DIR --json [--scheduler ADDRESS]"""

import argparse
import sys

from .chunks import CHUNKS_PER_THREAD
from .driver import SweepError, print_summary, run_sweep, stderr_progress


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m biped_sweep",
        description="Run a sweep spec (docs/sweeps.md) on a dask.distributed cluster: the same table, plots and "
                    "summary as `biped sweep SPEC`.")
    p.add_argument("spec", help="the sweep spec (TOML; examples/sweeps/)")
    p.add_argument("--out", metavar="DIR", help="where to write table.csv and the plots "
                                                "(default out/sweeps/<the spec's file stem>)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object on stdout")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask scheduler (tcp://HOST:PORT); default: a LocalCluster on 127.0.0.1 with "
                        "one single-threaded worker process per core")
    p.add_argument("--workers", type=int, metavar="N", help="LocalCluster only: N worker processes")
    p.add_argument("--chunk-runs", type=int, metavar="N",
                   help=f"runs per chunk (default: {CHUNKS_PER_THREAD} chunks per worker thread, each at least "
                        "~0.5 s of work)")
    p.add_argument("--max-unpacked-mib", type=int, metavar="MIB", help="passed to biped (the FMU importer's cap)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr (a line updated in place on a terminal, "
                                                       "else one line per finished chunk)")
    a = p.parse_args(argv)
    if a.workers is not None and (a.workers < 1 or a.scheduler):
        p.error("--workers takes N >= 1 and goes without --scheduler")
    if a.chunk_runs is not None and a.chunk_runs < 1:
        p.error("--chunk-runs takes N >= 1")
    try:
        s = run_sweep(a.spec, a.out, a.scheduler, n_workers=a.workers, chunk_runs=a.chunk_runs,
                      max_unpacked_mib=a.max_unpacked_mib, progress=None if a.quiet else stderr_progress)
    except (SweepError, OSError) as e:
        print(f"biped_sweep: error: {e}", file=sys.stderr)
        return 1
    print_summary(s, a.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
