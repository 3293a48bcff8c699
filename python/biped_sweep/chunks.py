"""How the runs of a sweep are cut into chunks of consecutive run indices."""

import math

# The cost of one run per step it is asked to walk, on one core of the 2-core machine of
# docs/benchmarks.md, in process and through the FMUs: below the measured averages of the
# example basins (0.47 and 0.7 ms; most of their runs fall within 1-3 s, a run that walks all
# its steps costs about 2 ms per step), so that chunks come out longer, not shorter, than planned.
SECONDS_PER_STEP = {"in-process": 0.3e-3, "fmu": 0.6e-3}

# Each chunk is at least this much work: a chunk costs one `biped` process start (about 10 ms,
# more where the gait's fixed point is found first) and a scheduler round trip.
MIN_CHUNK_SECONDS = 0.5

# Chunks per worker thread: enough that the last chunks, which end at different times, leave
# little idle time; few enough that each is long next to its overhead. Chunks of consecutive runs
# differ in cost where a grid's rows differ (on basin.toml's 10^4 runs, with 16 chunks the
# costliest held 8.7 % of the work, 1.4 times the mean, and the last one to finish left a worker
# idle for seconds: docs/benchmarks.md); with 32 per thread a chunk is 2-3 % of it.
CHUNKS_PER_THREAD = 32


def estimated_run_seconds(engine: str, steps: int) -> float:
    """The estimated cost of one run of `steps` steps on `engine` ("in-process" or "fmu")."""
    return SECONDS_PER_STEP.get(engine, SECONDS_PER_STEP["fmu"]) * max(1, steps)


def plan_chunks(runs: int, threads: int, run_seconds: float, chunk_runs: int | None = None):
    """The chunks of `runs` runs for `threads` worker threads, as (start, end) pairs covering
    0..runs in order: CHUNKS_PER_THREAD per thread, each at least MIN_CHUNK_SECONDS of work by
    the estimate `run_seconds`, or `chunk_runs` runs each when given."""
    if runs <= 0:
        return []
    if chunk_runs is None:
        by_count = math.ceil(runs / (max(1, threads) * CHUNKS_PER_THREAD))
        by_time = math.ceil(MIN_CHUNK_SECONDS / max(run_seconds, 1e-9))
        chunk_runs = max(by_count, by_time)
    chunk_runs = max(1, min(chunk_runs, runs))
    return [(a, min(a + chunk_runs, runs)) for a in range(0, runs, chunk_runs)]
