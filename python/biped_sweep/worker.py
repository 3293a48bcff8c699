"""What a dask worker does with one chunk: the `biped` binary on runs START..END of the spec.

The task is pure: its result is a function of its arguments (the spec's text, the FMUs' bytes,
the run range), so dask may run it again anywhere (after a worker died, or on a retry) and get
the same rows.
"""

import hashlib
import os
import pathlib
import shutil
import subprocess
import tempfile

REPO = pathlib.Path(__file__).resolve().parents[2]


def biped_binary() -> str:
    """The `biped` binary: $BIPED_BIN, else the repo's target/release/biped, else `biped` on PATH."""
    env = os.environ.get("BIPED_BIN")
    if env:
        return env
    built = REPO / "target" / "release" / "biped"
    if built.is_file():
        return str(built)
    found = shutil.which("biped")
    if found:
        return found
    raise RuntimeError(f"no biped binary: build it (cargo build --release -p biped in {REPO}) or set BIPED_BIN")


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _cache_dir() -> pathlib.Path:
    """This worker's folder for specs and FMUs: inside its dask local directory (one per worker
    process, removed with it), or a temporary folder outside a worker."""
    try:
        from distributed import get_worker
        base = pathlib.Path(get_worker().local_directory)
    except (ImportError, ValueError):
        base = pathlib.Path(tempfile.gettempdir())
    d = base / "biped_sweep"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _materialise(folder: pathlib.Path, name: str, data: bytes) -> pathlib.Path:
    """`folder/name` holding `data`, written once (atomically: a partial file never has the name)."""
    path = folder / name
    if not path.is_file():
        fd, part = tempfile.mkstemp(dir=folder, prefix=f".{name}.")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(part, path)
    return path


def run_chunk(spec_text: str, fmus: dict, start: int, end: int, max_unpacked_mib: int | None = None):
    """Runs START..END of the spec on this worker and returns (header, rows): the CSV header
    line and the rows' bytes, exactly as `biped sweep` writes them.

    `fmus` maps "plant" and "controller" to the archives' bytes (FMU specs): they are written
    once per worker under their SHA-256 and unpacked once per worker by `biped --fmu-cache`
    into a folder named by the same hash."""
    cache = _cache_dir()
    spec = _materialise(cache, f"spec-{sha256(spec_text.encode())}.toml", spec_text.encode())
    args = [biped_binary(), "sweep", str(spec), "--runs", f"{start}..{end}", "--threads", "1", "--no-plots",
            "--quiet", "--json"]
    for role, data in fmus.items():
        path = _materialise(cache, f"{sha256(data)}.fmu", data)
        args += [f"--{role}-fmu", str(path)]
    if fmus:
        args += ["--fmu-cache", str(cache / "unpacked")]
    if max_unpacked_mib is not None:
        args += ["--max-unpacked-mib", str(max_unpacked_mib)]
    with tempfile.TemporaryDirectory(dir=cache, prefix="chunk-") as out:
        args += ["--out", out]
        p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if p.returncode != 0:
            raise RuntimeError(f"biped sweep --runs {start}..{end} failed ({p.returncode}): "
                               f"{p.stderr.decode(errors='replace').strip()}")
        table = (pathlib.Path(out) / "table.csv").read_bytes()
    header, sep, rows = table.partition(b"\n")
    if not sep:
        raise RuntimeError(f"biped sweep --runs {start}..{end}: no table header")
    return header + b"\n", rows
