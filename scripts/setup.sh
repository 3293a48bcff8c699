#!/usr/bin/env bash
# Installs what the project needs on a fresh Debian machine of this kind:
# Debian packages (C compiler, BLAS/LAPACK, valgrind for the memcheck of tests/c, the CSDP solver `biped synth --solver csdp`
# can use, libclang and its builtin headers for the bindgen build of the published `fmi` crate in tests/fmi-crate-check,
# DejaVu fonts for the text of the PNG plots of `biped sweep`)
# and a Python venv (.venv) with
# fmpy, pytest, numpy, matplotlib and dask.distributed, with the repo's python/ folder on its path (a .pth file) so that
# `.venv/bin/python -m biped_sweep` works from anywhere, dask workers included. Idempotent: quick when all is there.
set -euo pipefail
cd "$(dirname "$0")/.."

apt_packages=(gcc libc6-dev make pkg-config libopenblas-dev coinor-csdp valgrind libclang1-14 libclang-common-14-dev fonts-dejavu-core)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating the Python venv .venv"
  python3 -m venv .venv
fi
if ! .venv/bin/python -c "import fmpy, pytest, numpy, matplotlib, dask.distributed" 2>/dev/null; then
  echo "setup: installing Python packages into .venv"
  .venv/bin/pip install -q -r tests/python/requirements.txt
fi
# python/biped_sweep (the dask front end of `biped sweep`) on the venv's path, no build step: a .pth file
site=$(.venv/bin/python -c "import sysconfig; print(sysconfig.get_paths()['purelib'])")
pth="$PWD/python"
if [ "$(cat "$site/biped_sweep.pth" 2>/dev/null)" != "$pth" ]; then
  echo "$pth" >"$site/biped_sweep.pth"
fi
