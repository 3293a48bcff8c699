"""biped_sweep: `biped sweep SPEC` on a dask.distributed cluster.

`python -m biped_sweep SPEC --out DIR --json [--scheduler ADDRESS]` splits the runs of a sweep
spec (docs/sweeps.md) into chunks of consecutive run indices, runs each chunk on a dask worker
with the project's own engine (the `biped` binary: `biped sweep SPEC --runs START..END
--no-plots`), gathers the chunks' CSV rows, writes them in run order as DIR/table.csv (the same
file, byte for byte, as `biped sweep SPEC` writes) and has `biped` draw the plots from it.
Without --scheduler it starts a LocalCluster on 127.0.0.1 (one worker process per core, one
thread each). The design is in docs/sweeps.md, "On a dask cluster".
"""

from .driver import run_sweep
from .chunks import plan_chunks

__all__ = ["run_sweep", "plan_chunks"]
